# evo_proto: the generated messages and gRPC stubs of proto/evo/v1 (server and clients share them).
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_program(EVO_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)

set(evo_proto_src ${CMAKE_CURRENT_SOURCE_DIR}/evo/v1/evo.proto ${CMAKE_CURRENT_SOURCE_DIR}/evo/v1/field_rule.proto)
# the Python client (client/python) generates its modules from the same files
set(EVO_PROTO_SOURCES ${evo_proto_src} PARENT_SCOPE)
set(evo_proto_out ${CMAKE_CURRENT_BINARY_DIR}/evo/v1)
set(evo_proto_generated
  ${evo_proto_out}/evo.pb.cc ${evo_proto_out}/evo.pb.h
  ${evo_proto_out}/field_rule.pb.cc ${evo_proto_out}/field_rule.pb.h
  ${evo_proto_out}/evo.grpc.pb.cc ${evo_proto_out}/evo.grpc.pb.h)
add_custom_command(
  OUTPUT ${evo_proto_generated}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${evo_proto_out}
  COMMAND protobuf::protoc
    --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
    --cpp_out=${CMAKE_CURRENT_BINARY_DIR}
    --grpc_out=${CMAKE_CURRENT_BINARY_DIR}
    --plugin=protoc-gen-grpc=${EVO_GRPC_CPP_PLUGIN}
    ${evo_proto_src}
  DEPENDS ${evo_proto_src}
  COMMENT "protoc: evo/v1/evo.proto, evo/v1/field_rule.proto")

add_library(evo_proto STATIC ${evo_proto_generated} evo/v1/job_state.cpp)
target_include_directories(evo_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(evo_proto PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(evo_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# generated code is not ours to warn about
set_source_files_properties(${evo_proto_generated} PROPERTIES COMPILE_OPTIONS -w)
