"""The messages (evo_pb2, field_rule_pb2) and the stub (evo_pb2_grpc) of evo.v1, generated from proto/evo/v1 when
evo is built."""
