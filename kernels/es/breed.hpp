// Initialisation and breeding (one-point crossover + per-gene Gaussian mutation).
//
// Crossover and mutation are one operator here: both touch every gene of every child
// once, so fusing them makes breeding a single pass over memory (read the parent's
// gene, write the child's) instead of two. Work is split into quads of 4 genes, the
// unit of a 16-byte load; the draws are keyed by gene position (a gene, its quad, its group
// of four quads), never by thread, so the split changes nothing.
#pragma once

#include <cstdint>

#include "es/population.hpp"
#include "evo/hd.hpp"
#include "evo/rng.hpp"
#include "evo/status.hpp"
#include "gpu/stream.hpp"

namespace evo::es {

// Four consecutive genes.
struct Quad {
  float v[4];
};

EVO_HD float clamp_gene(const EsConstants& c, float x) { return x < c.lower ? c.lower : (x > c.upper ? c.upper : x); }

// Genes 4q .. 4q + 3 of initial individual i (generation 0); padding past L is 0.
EVO_HD Quad init_quad(const EsConstants& c, int i, int q) {
  Quad out;
  const Draw d =
      philox_draw(c.seed, 0, static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(q), Purpose::kInitUniform);
  const float range = c.upper - c.lower;
  for (int t = 0; t < 4; ++t) {
    const int k = 4 * q + t;
    float x = 0.0f;
    if (k < c.length) {
      if (c.init == InitDistribution::kUniform) {
        x = c.lower + unit_float(d.w[t]) * range;
      } else {
        const float z =
            normal_draw(c.seed, 0, static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(k), Purpose::kInitNormal);
        x = c.init_mean + c.init_sigma * z;
      }
      x = clamp_gene(c, x);
    }
    out.v[t] = x;
  }
  return out;
}

// A gene after its mutation fired with deviate z ~ N(0, 1): x + sigma * z, clamped.
EVO_HD float apply_deviate(const EsConstants& c, float x, float z) { return clamp_gene(c, x + c.mutation_sigma * z); }

// The deviate of gene k of offspring j of generation g.
EVO_HD_COLD float mutation_deviate(const EsConstants& c, std::uint32_t g, int j, int k) {
  return normal_draw(c.seed, g, static_cast<std::uint32_t>(j), static_cast<std::uint32_t>(k), Purpose::kMutateNormal);
}

// Mutation draws, in two levels so that most genes cost no draw of their own: each gene fires
// with the mutation rate p, independently, but one draw decides for a group of four quads (16
// genes) which quads have any gene that fires (probability 1 - (1 - p)^4 each), and only such
// a quad draws which of its genes do, the first that fires by its conditional probability and
// the ones after it with p (population.hpp's thresholds). The result is the same distribution
// as a draw per gene.

// Bit k: whether quad 4m + k of offspring j has a gene that fires in generation g.
EVO_HD unsigned quads_that_mutate(const EsConstants& c, std::uint32_t g, int j, int m) {
  const Draw d =
      philox_draw(c.seed, g, static_cast<std::uint32_t>(j), static_cast<std::uint32_t>(m), Purpose::kMutateGate);
  unsigned bits = 0;
  for (int k = 0; k < 4; ++k) {
    if (d.w[k] < c.quad_mutation_threshold) bits |= 1u << k;
  }
  return bits;
}

// Bit t: whether gene 4q + t fires, for a quad q that has a gene that fires (padding past L
// never does).
EVO_HD unsigned genes_that_mutate(const EsConstants& c, std::uint32_t g, int j, int q) {
  const Draw d =
      philox_draw(c.seed, g, static_cast<std::uint32_t>(j), static_cast<std::uint32_t>(q), Purpose::kMutatePattern);
  unsigned mask = 0;
  for (int t = 0; t < 4; ++t) {
    if (d.w[t] < (mask == 0 ? c.first_mutation_threshold[t] : c.mutation_threshold)) mask |= 1u << t;
  }
  for (int t = 0; t < 4; ++t) {
    if (4 * q + t >= c.length) mask &= ~(1u << t);
  }
  return mask;
}

// Sets the genes of quad q that lie past L (row padding) to 0.
EVO_HD void zero_padding(const EsConstants& c, int q, Quad& x) {
  for (int t = 0; t < 4; ++t) {
    if (4 * q + t >= c.length) x.v[t] = 0.0f;
  }
}

// Mutates quad q of offspring j of generation g in place, given whether it has a gene that
// fires (quads_that_mutate): the CPU path; the CUDA kernel computes the same draws and deviates
// cooperatively per warp and applies them the same way.
EVO_HD void mutate_quad(const EsConstants& c, std::uint32_t g, int j, int q, bool mutates, Quad& x) {
  const unsigned mask = mutates ? genes_that_mutate(c, g, j, q) : 0u;
  for (int t = 0; t < 4; ++t) {
    if (mask & (1u << t)) x.v[t] = apply_deviate(c, x.v[t], mutation_deviate(c, g, j, 4 * q + t));
  }
  zero_padding(c, q, x);
}

// Quads per genome row.
EVO_HD int quads_per_row(const EsConstants& c) { return c.row_stride / 4; }

// Fills the first mu rows with the initial population and sets offspring_slot[i] = i
// (so that evaluation and replacement treat generation 0 as mu offspring of nobody).
void init_population_ref(const EsConstants& c, PopulationView& v, int threads);

// Breeds the lambda offspring of generation g from the plan into their rows.
void breed_ref(const EsConstants& c, PopulationView& v, std::uint32_t g, int threads);

// The largest block the breeding kernel can be launched with.
int breed_cuda_max_block();

// CUDA versions: same results; block = threads per block (a launch shape, tuned).
Status init_population_cuda(const EsConstants& c, PopulationView& v, gpu::Stream stream, int block);
Status breed_cuda(const EsConstants& c, PopulationView& v, std::uint32_t g, gpu::Stream stream, int block);

}  // namespace evo::es
