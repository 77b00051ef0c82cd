// The reference shard controller, and the checks that both controllers share.
#include "control/shard_controller.hpp"

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "control/elman.hpp"
#include "control/shard_controller_checks.hpp"

namespace evo::control {

Status check_shard_controller(const ElmanShape& shape, int capacity, int shards) {
  if (shape.inputs < 0 || shape.hidden < 0 || shape.outputs < 0) {
    return invalid_argument("controller shape inputs = " + std::to_string(shape.inputs) + ", hidden = " +
                            std::to_string(shape.hidden) + ", outputs = " + std::to_string(shape.outputs) +
                            " must be >= 0");
  }
  if (capacity < 1) return invalid_argument("controller capacity = " + std::to_string(capacity) + " must be >= 1");
  if (shards < 1 || shards > kMaxShards) {
    return invalid_argument("controller shards = " + std::to_string(shards) + " is out of range: must be in [1, " +
                            std::to_string(kMaxShards) + "]");
  }
  return Status::ok();
}

Status check_begin(const ShardController& c, const tasks::GenomeBatch& g, int trials) {
  if (trials < 1) return invalid_argument("controller trials = " + std::to_string(trials) + " must be >= 1");
  if (g.count < 0 || static_cast<std::int64_t>(g.count) * trials > c.capacity()) {
    return invalid_argument("controller robots = " + std::to_string(g.count) + " genomes x " + std::to_string(trials) +
                            " trials is out of range: must be in [0, " + std::to_string(c.capacity()) + "]");
  }
  if (g.count > 0 && (g.genes == nullptr || g.rows == nullptr)) {
    return invalid_argument("controller genomes: genes and rows must not be null");
  }
  if (g.row_stride < c.shape().genome_length()) {
    return invalid_argument("controller genomes row_stride = " + std::to_string(g.row_stride) +
                            " is less than the genome length " + std::to_string(c.shape().genome_length()));
  }
  return Status::ok();
}

Status check_launch(const ShardController& c, int robots, int shard, int first, int count) {
  if (shard < 0 || shard >= c.shards()) {
    return invalid_argument("controller shard = " + std::to_string(shard) + " is out of range: must be in [0, " +
                            std::to_string(c.shards()) + ")");
  }
  if (first < 0 || count < 0 || first + count > robots) {
    return invalid_argument("controller robots [" + std::to_string(first) + ", " + std::to_string(first + count) +
                            ") are out of range: this evaluation has " + std::to_string(robots));
  }
  return Status::ok();
}

namespace {

class HostShardController final : public ShardController {
 public:
  HostShardController(const ElmanShape& shape, int capacity, int shards)
      : shape_(shape),
        capacity_(capacity),
        shards_(shards),
        sensors_(static_cast<std::size_t>(capacity) * shape.inputs),
        actions_(static_cast<std::size_t>(capacity) * shape.outputs),
        context_(static_cast<std::size_t>(capacity) * shape.hidden),
        rows_(static_cast<std::size_t>(capacity)) {}

  const ElmanShape& shape() const override { return shape_; }
  int capacity() const override { return capacity_; }
  int shards() const override { return shards_; }
  float* sensors() override { return sensors_.data(); }
  float* actions() override { return actions_.data(); }

  Status begin(const tasks::GenomeBatch& g, int trials) override {
    EVO_RETURN_IF_ERROR(check_begin(*this, g, trials));
    genes_ = g.genes;
    row_stride_ = g.row_stride;
    robots_ = g.count * trials;
    for (int r = 0; r < robots_; ++r) rows_[static_cast<std::size_t>(r)] = g.rows[r / trials];
    return Status::ok();
  }

  Status launch(int shard, int first, int count, bool reset) override {
    EVO_RETURN_IF_ERROR(check_launch(*this, robots_, shard, first, count));
    float* context = context_.data() + static_cast<std::int64_t>(first) * shape_.hidden;
    if (reset) std::fill_n(context, static_cast<std::int64_t>(count) * shape_.hidden, 0.0f);
    const ElmanBatch b{shape_,
                       genes_,
                       row_stride_,
                       rows_.data() + first,
                       count,
                       sensors_.data() + static_cast<std::int64_t>(first) * shape_.inputs,
                       context,
                       actions_.data() + static_cast<std::int64_t>(first) * shape_.outputs};
    const auto t0 = std::chrono::steady_clock::now();
    elman_step_ref(b, 1);
    times_.controller_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return Status::ok();
  }

  Status wait(int) override { return Status::ok(); }
  ControllerTimes times() const override { return times_; }

 private:
  ElmanShape shape_;
  int capacity_;
  int shards_;
  std::vector<float> sensors_, actions_, context_;
  std::vector<std::int32_t> rows_;  // [capacity] genome row of robot r
  const float* genes_ = nullptr;
  std::int64_t row_stride_ = 0;
  int robots_ = 0;
  ControllerTimes times_;
};

}  // namespace

Expected<std::unique_ptr<ShardController>> make_host_shard_controller(const ElmanShape& shape, int capacity,
                                                                      int shards) {
  EVO_RETURN_IF_ERROR(check_shard_controller(shape, capacity, shards));
  return std::unique_ptr<ShardController>(new HostShardController(shape, capacity, shards));
}

}  // namespace evo::control
