// One generation of ES operators (select, crossover, mutate, replace, stats; evaluation
// excluded) on the CUDA engine and on the single-threaded CPU reference, side by side in
// one run, with achieved bandwidth against this card's measured device-to-device copy.
//
//   es_generation_bench [--sizes 100x512,1000x65536] [--json out.json] [--cpu-seconds 2]
//                       [--mutation-rate 0.01] [--no-cpu] [--phases]
//
// A generation is one tell(): replacement and statistics (read on the host when the step ends),
// then the next generation's selection and breeding, which the CUDA engine queues behind the
// step; back to back, each tell() waits for the breeding before it, so the median is the
// generation's time. --phases also times the step alone: a tell() after a device
// synchronisation, and that synchronisation after it (the breeding).
#include <cuda_runtime.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "cuda_bench.hpp"
#include "es/engine.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Size {
  int mu;
  int length;
};

std::vector<Size> parse_sizes(const std::string& text) {
  std::vector<Size> sizes;
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t comma = text.find(',', at);
    const std::string item = text.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    const std::size_t x = item.find('x');
    sizes.push_back({std::stoi(item.substr(0, x)), std::stoi(item.substr(x + 1))});
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  return sizes;
}

// Median seconds of one tell (the stats come back to the host each time).
double time_generation(evo::es::Engine& e, int reps) {
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const auto start = Clock::now();
    if (!e.tell()) {
      std::fprintf(stderr, "generation failed\n");
      std::exit(1);
    }
    t.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Median seconds of tell() on an idle device (until the step's statistics are read), and of the
// device synchronisation after it (the breeding queued behind the step), timed apart.
std::pair<double, double> time_phases(evo::es::Engine& e, int reps) {
  std::vector<double> step, breed;
  for (int r = 0; r < reps; ++r) {
    if (cudaDeviceSynchronize() != cudaSuccess) std::exit(1);
    const auto start = Clock::now();
    if (!e.tell()) std::exit(1);
    const auto stepped = Clock::now();
    if (cudaDeviceSynchronize() != cudaSuccess) std::exit(1);
    step.push_back(std::chrono::duration<double>(stepped - start).count());
    breed.push_back(std::chrono::duration<double>(Clock::now() - stepped).count());
  }
  std::sort(step.begin(), step.end());
  std::sort(breed.begin(), breed.end());
  return {step[step.size() / 2], breed[breed.size() / 2]};
}

std::unique_ptr<evo::es::Engine> started(const Size& s, evo::Backend backend, float mutation_rate,
                                         std::string* refusal) {
  evo::JobSpec spec;
  spec.task = "sphere";
  spec.dimensions = s.length;
  spec.es.population = s.mu;
  spec.es.mutation_rate = mutation_rate;
  spec.backend = backend;
  spec.threads = 1;
  auto e = evo::es::make_engine(*evo::compile_job(spec));
  if (!e) {
    *refusal = e.status().message();
    return nullptr;
  }
  if (!(*e)->start()) std::exit(1);
  return std::move(*e);
}

}  // namespace

int main(int argc, char** argv) {
  std::string sizes_text =
      "100x512,100x1024,100x65536,100x1048576,1000x512,1000x1024,1000x65536,1000x1048576,"
      "10000x512,10000x1024,10000x65536,10000x1048576";
  std::string json_path;
  double cpu_seconds = 2.0;
  float mutation_rate = 0.01f;
  bool with_cpu = true;
  bool phases = false;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--no-cpu") {
      with_cpu = false;
      continue;
    }
    if (flag == "--phases") {
      phases = true;
      continue;
    }
    if (i + 1 >= argc) break;
    if (flag == "--sizes") sizes_text = argv[i + 1];
    if (flag == "--json") json_path = argv[i + 1];
    if (flag == "--cpu-seconds") cpu_seconds = std::atof(argv[i + 1]);
    if (flag == "--mutation-rate") mutation_rate = static_cast<float>(std::atof(argv[i + 1]));
    ++i;
  }
  cudaDeviceProp prop{};
  evo::bench::check(cudaGetDeviceProperties(&prop, 0), "cudaGetDeviceProperties");
  const double copy_bw = evo::bench::copy_bandwidth();
  std::printf("mutation rate %g\n", mutation_rate);
  std::printf("device: %s; measured device-to-device copy: %.0f GB/s (read + write)\n", prop.name, copy_bw / 1e9);
  std::printf("%7s %9s | %10s %10s %9s | %9s %7s | %s\n", "mu", "L", "gpu_us", "cpu_us", "speedup", "GB/s", "of_copy",
              "launch");
  std::string json = "[";
  for (const Size& s : parse_sizes(sizes_text)) {
    std::string refusal;
    auto gpu = started(s, evo::Backend::kCuda, mutation_rate, &refusal);
    if (!gpu) {
      std::printf("%7d %9d | skipped: %s\n", s.mu, s.length, refusal.c_str());
      continue;
    }
    // warm-up: the first generation tunes the launch shapes
    for (int w = 0; w < 3; ++w) (void)gpu->step();
    const double gpu_s = time_generation(*gpu, 50);
    if (phases) {
      const auto [step_s, breed_s] = time_phases(*gpu, 50);
      std::printf("%7d %9d | phases: step %.1f us, then the breeding %.1f us\n", s.mu, s.length, step_s * 1e6,
                  breed_s * 1e6);
    }
    const auto shape = gpu->launch_shape();
    gpu.reset();
    // CPU reference, one thread; few repetitions at the big sizes
    auto cpu = with_cpu ? started(s, evo::Backend::kCpu, mutation_rate, &refusal) : nullptr;
    double cpu_s = 0.0;
    if (cpu) {
      const double once = time_generation(*cpu, 1);
      const int reps = std::clamp(static_cast<int>(cpu_seconds / once), 1, 20);
      cpu_s = reps > 1 ? time_generation(*cpu, reps) : once;
    }
    // fewest bytes a generation must move: each child gene read once from a parent and
    // written once, plus about 48 bytes of fitness, keys, wheel and plan per pool entry
    const double bytes = 8.0 * s.mu * static_cast<double>(s.length) + 48.0 * 2 * s.mu;
    const double bw = bytes / gpu_s;
    std::printf("%7d %9d | %10.1f %10.1f %8.0fx | %9.0f %6.0f%% | block %d\n", s.mu, s.length, gpu_s * 1e6, cpu_s * 1e6,
                cpu_s / gpu_s, bw / 1e9, 100.0 * bw / copy_bw, shape.breed_block);
    std::fflush(stdout);
    char row[256];
    std::snprintf(row, sizeof row,
                  "%s{\"mu\": %d, \"L\": %d, \"gpu_ms\": %.6f, \"cpu_ms\": %.6f, \"gbps\": %.1f, \"copy_gbps\": %.1f}",
                  json.size() > 1 ? ", " : "", s.mu, s.length, gpu_s * 1e3, cpu_s * 1e3, bw / 1e9, copy_bw / 1e9);
    json += row;
  }
  json += "]\n";
  if (!json_path.empty()) {
    if (std::FILE* f = std::fopen(json_path.c_str(), "w")) {
      std::fputs(json.c_str(), f);
      std::fclose(f);
    }
  }
  return 0;
}
