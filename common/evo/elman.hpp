// The Elman recurrent controller: definition, genome layout and one neuron's arithmetic,
// shared by the CPU reference and the CUDA kernel.
//
//   h_t = tanh(W_x x_t + W_c h_{t-1} + b_h)     hidden layer; its copy is the context
//   y_t = tanh(W_y h_t + b_y)                   outputs in [-1, 1] (tasks scale them)
//
// Genome layout (one gene per weight or bias), neuron by neuron so that a neuron's
// weights are contiguous and a warp reads them coalesced:
//   hidden neuron i, i in [0, H):  [W_x row i (S) | W_c row i (H) | b_h[i]]   S + H + 1 genes
//   output neuron o, o in [0, A):  [W_y row o (H) | b_y[o]]                   H + 1 genes
// Hidden neuron i starts at i (S + H + 1); output o at H (S + H + 1) + o (H + 1).
//
// Every pre-activation is a lane_sum (fixed order) of exact double products of float
// weights and float inputs, so the CPU and the GPU compute the same bits.
#pragma once

#include <cstdint>

#include "evo/hd.hpp"
#include "evo/hd_math.hpp"
#include "evo/lane_sum.hpp"

namespace evo {

// The sizes of an Elman network.
struct ElmanShape {
  int inputs;   // S: sensor values per control step
  int hidden;   // H: hidden (and context) neurons
  int outputs;  // A: actions per control step

  // genes of one hidden neuron
  EVO_HD int hidden_row() const { return inputs + hidden + 1; }
  // genes of one output neuron
  EVO_HD int output_row() const { return hidden + 1; }
  // genes of the whole network
  EVO_HD std::int64_t genome_length() const {
    return static_cast<std::int64_t>(hidden) * hidden_row() + static_cast<std::int64_t>(outputs) * output_row();
  }
  // offset of output neuron o's genes
  EVO_HD std::int64_t output_offset(int o) const {
    return static_cast<std::int64_t>(hidden) * hidden_row() + static_cast<std::int64_t>(o) * output_row();
  }
};

// tanh from our exp: 1 - 2 / (e^{2x} + 1), saturated past |x| = 20 (where it is 1 in float).
EVO_HD float hd_tanh(double x) {
  if (x > 20.0) return 1.0f;
  if (x < -20.0) return -1.0f;
  return static_cast<float>(1.0 - 2.0 / (hd_exp(2.0 * x) + 1.0));
}

// The pre-activation sum_k w[k] * in(k) for k in [0, n), in lane_sum order, on the host.
template <class Input>
double neuron_sum_host(const float* w, int n, Input in) {
  return lane_sum_host(n, [&](int k) { return static_cast<double>(w[k]) * static_cast<double>(in(k)); });
}

}  // namespace evo
