// CPU reference of the batched Elman step.
#include <vector>

#include "control/elman.hpp"
#include "evo/parallel.hpp"

namespace evo::control {

void elman_step_ref(const ElmanBatch& b, int threads) {
  const ElmanShape& s = b.shape;
  parallel_for(b.count, threads, [&](int r) {
    const float* w = b.genes + static_cast<std::int64_t>(b.rows[r]) * b.row_stride;
    const float* x = b.sensors + static_cast<std::int64_t>(r) * s.inputs;
    float* context = b.context + static_cast<std::int64_t>(r) * s.hidden;
    // inputs of a hidden neuron: sensors, then the context, then 1 for the bias
    auto hidden_input = [&](int k) {
      return k < s.inputs ? x[k] : (k < s.inputs + s.hidden ? context[k - s.inputs] : 1.0f);
    };
    std::vector<float> h(static_cast<std::size_t>(s.hidden));
    for (int i = 0; i < s.hidden; ++i) {
      h[static_cast<std::size_t>(i)] =
          hd_tanh(neuron_sum_host(w + static_cast<std::int64_t>(i) * s.hidden_row(), s.hidden_row(), hidden_input));
    }
    float* y = b.actions + static_cast<std::int64_t>(r) * s.outputs;
    for (int o = 0; o < s.outputs; ++o) {
      y[o] = hd_tanh(neuron_sum_host(w + s.output_offset(o), s.output_row(),
                                     [&](int k) { return k < s.hidden ? h[static_cast<std::size_t>(k)] : 1.0f; }));
    }
    for (int i = 0; i < s.hidden; ++i) context[i] = h[static_cast<std::size_t>(i)];
  });
}

}  // namespace evo::control
