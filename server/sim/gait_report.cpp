#include "sim/gait_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include <nlohmann/json.hpp>

#include "sim/episode_plan.hpp"

namespace evo::sim {
namespace {

constexpr double kGravity = 9.81;       // for the cost of transport, m/s^2 (the world's own gravity may differ)
constexpr double kSettlingSlip = 0.02;  // m a foot may slide as its contacts settle, not sliding

double degrees(double cosine) { return std::acos(std::clamp(cosine, -1.0, 1.0)) * 180.0 / 3.14159265358979323846; }

// The robot's feet by their body names.
std::vector<std::string> foot_names(const RobotModel& model) {
  std::vector<std::string> names;
  for (const int f : model.feet) names.push_back(model.bodies[static_cast<std::size_t>(f)].name);
  return names;
}

// Runs one checked episode on `world`.
Expected<CheckedEpisode> checked(RobotWorld& world, const JobModel& m, const std::vector<float>& genome,
                                 const WalkParams& walk, const EpisodeStart* start, const Destination* destination,
                                 const ObservationNorm& norm, const std::vector<std::string>& feet,
                                 EpisodeScratch& scratch) {
  EpisodeSetup setup;
  setup.walk = &walk;
  setup.start = start;
  setup.destination = destination;
  setup.norm = norm.mean.empty() ? nullptr : &norm;
  auto r = run_walk_episode(world, m.controller, genome.data(), setup, scratch);
  if (!r) return r.status();
  CheckedEpisode e{*r, walking_failures(*r, m.check, feet)};
  if (destination != nullptr) {
    // toward a destination the distance walked is not the measure: how near the robot ended is
    std::erase_if(e.failures, [](const std::string& f) { return f.starts_with("walked "); });
    if (r->goal_distance > m.check.goal_radius) {
      e.failures.push_back(
          fmt::format("ended {:.2f} m from its destination (at most {} m)", r->goal_distance, m.check.goal_radius));
    }
  }
  return e;
}

nlohmann::json episode_json(const CheckedEpisode& e, const std::vector<std::string>& feet, double mass) {
  const EpisodeResult& r = e.result;
  const GaitMetrics& g = r.gait;
  nlohmann::json footfalls = nlohmann::json::object();
  for (std::size_t f = 0; f < feet.size() && f < g.footfalls.size(); ++f) footfalls[feet[f]] = g.footfalls[f];
  const double transport = r.distance > 0.0 ? g.energy / (mass * kGravity * r.distance) : 0.0;
  return {{"walks", e.failures.empty()},
          {"failures", e.failures},
          {"distance_m", r.distance},
          {"seconds", r.seconds},
          {"fell", r.fell},
          {"blew_up", r.blew_up},
          {"mean_speed_m_per_s", r.seconds > 0.0 ? r.distance / r.seconds : 0.0},
          {"lowest_height_fraction", g.min_height_fraction},
          {"largest_tilt_degrees", degrees(g.min_uprightness)},
          {"lateral_drift_m", g.lateral_drift},
          {"footfalls", footfalls},
          {"alternations", g.alternations},
          {"slip_m", g.slip},
          {"non_foot_contact_seconds", g.non_foot_seconds},
          {"energy_j", g.energy},
          {"cost_of_transport", transport},
          {"goal_distance_m", r.goal_distance}};
}

}  // namespace

int GaitReport::passed_starts() const {
  return static_cast<int>(
      std::count_if(starts.begin(), starts.end(), [](const CheckedEpisode& e) { return e.failures.empty(); }));
}

bool GaitReport::passes() const { return walk.failures.empty() && goal_reached >= goal_needed; }

bool GaitReport::walks() const {
  return passes() && passed_starts() >= passes_needed &&
         (!long_run || (!long_walk.result.fell && !long_walk.result.blew_up));
}

std::vector<std::string> walking_failures(const EpisodeResult& r, const WalkCheck& c,
                                          const std::vector<std::string>& feet) {
  if (r.blew_up) return {"the simulation blew up (a numeric explosion)"};
  std::vector<std::string> f;
  const GaitMetrics& g = r.gait;
  if (r.fell) f.push_back(fmt::format("fell after {:.2f} s", r.seconds));
  if (g.min_height_fraction < c.upright.min_height_fraction) {
    f.push_back(fmt::format("the torso dropped to {:.0f}% of its height (at least {:.0f}%)",
                            100.0 * g.min_height_fraction, 100.0 * c.upright.min_height_fraction));
  }
  if (g.min_uprightness < c.upright.min_uprightness) {
    f.push_back(fmt::format("the torso tilted {:.0f} degrees (at most {:.0f})", degrees(g.min_uprightness),
                            degrees(c.upright.min_uprightness)));
  }
  if (r.distance < c.distance) f.push_back(fmt::format("walked {:.2f} m of {} m", r.distance, c.distance));
  if (g.non_foot_seconds > 0.0) {
    f.push_back(fmt::format("a body other than a foot touched the ground for {:.2f} s (crawling or kneeling)",
                            g.non_foot_seconds));
  }
  const int total = std::accumulate(g.footfalls.begin(), g.footfalls.end(), 0);
  for (std::size_t k = 0; k < g.footfalls.size(); ++k) {
    const std::string name = k < feet.size() ? feet[k] : fmt::format("foot {}", k);
    if (g.footfalls[k] == 0) {
      f.push_back(fmt::format("{} never stepped", name));
    } else if (static_cast<double>(g.footfalls[k]) > c.max_foot_share * total) {
      f.push_back(fmt::format("{} made {:.0f}% of the footfalls (at most {:.0f}%: hopping on one foot)", name,
                              100.0 * g.footfalls[k] / total, 100.0 * c.max_foot_share));
    }
  }
  // each foot's slide on the ground, on average, against the distance (a few centimetres are contact settling)
  const double slip = g.footfalls.empty() ? 0.0 : g.slip / static_cast<double>(g.footfalls.size());
  if (slip > kSettlingSlip && slip > c.max_slip_fraction * std::max(r.distance, 0.0)) {
    f.push_back(fmt::format("the feet slid {:.2f} m each on the ground (at most {:.0f}% of the distance: sliding)",
                            slip, 100.0 * c.max_slip_fraction));
  }
  return f;
}

Expected<GaitReport> gait_report(const JobModel& m, const std::vector<float>& genome, const ObservationNorm& norm) {
  if (!is_robot_task(m.kind)) return invalid_argument("a gait report needs a robot task (walk, goal)");
  std::optional<ThreadPhysics> physics;
  EVO_RETURN_IF_ERROR(use_ode_on_this_thread(physics));
  auto world = RobotWorld::create(*m.robot, m.physics);
  if (!world) return world.status();
  GaitReport report;
  report.mass = world->total_mass();
  report.feet = foot_names(*m.robot);
  const WalkCheck& c = m.check;
  WalkParams walk = m.walk;
  walk.seconds = c.seconds;
  EpisodeScratch scratch;
  std::vector<Destination> goals;
  if (m.kind == TaskKind::kGoal) {
    goals = draw_destinations(m.spec.goal(), m.seed, kCheckDestinations, c.goal_trials);
    report.goal_needed = c.goal_reached;
    report.goal_radius = c.goal_radius;
  }
  const Destination* first_goal = goals.empty() ? nullptr : &goals.front();

  auto walked = checked(*world, m, genome, walk, nullptr, first_goal, norm, report.feet, scratch);
  if (!walked) return walked.status();
  report.walk = std::move(*walked);
  for (const Destination& d : goals) {
    auto e = checked(*world, m, genome, walk, nullptr, &d, norm, report.feet, scratch);
    if (!e) return e.status();
    report.goal_misses.push_back(e->result.goal_distance);
    if (e->result.goal_distance <= c.goal_radius && !e->result.fell && !e->result.blew_up) ++report.goal_reached;
  }
  report.passes_needed = c.passes;
  for (int k = 0; k < c.starts; ++k) {
    const EpisodeStart start = draw_start(c.noise, m.robot->dof(), m.physics.dt, m.seed, kCheckStartGeneration, k);
    auto e = checked(*world, m, genome, walk, &start, first_goal, norm, report.feet, scratch);
    if (!e) return e.status();
    report.starts.push_back(std::move(*e));
  }
  if (c.long_seconds > 0.0) {
    report.long_run = true;
    WalkParams long_walk = m.walk;
    long_walk.seconds = c.long_seconds;
    auto e = checked(*world, m, genome, long_walk, nullptr, first_goal, norm, report.feet, scratch);
    if (!e) return e.status();
    report.long_walk = std::move(*e);
  }
  return report;
}

std::string gait_report_text(const GaitReport& r, const WalkCheck& c) {
  const EpisodeResult& w = r.walk.result;
  const GaitMetrics& g = w.gait;
  std::string out;
  out += fmt::format("gait over {} s from the initial pose: {:.2f} m forward at {:.2f} m/s, {}\n", c.seconds,
                     w.distance, w.seconds > 0.0 ? w.distance / w.seconds : 0.0,
                     w.blew_up ? "blew up"
                     : w.fell  ? fmt::format("fell at {:.2f} s", w.seconds)
                               : "did not fall");
  out += fmt::format("  torso: lowest {:.0f}% of its height, largest tilt {:.0f} degrees, drifted {:.2f} m sideways\n",
                     100.0 * g.min_height_fraction, degrees(g.min_uprightness), g.lateral_drift);
  std::string steps;
  for (std::size_t f = 0; f < g.footfalls.size(); ++f) {
    steps += fmt::format("{}{} {}", f == 0 ? "" : ", ", f < r.feet.size() ? r.feet[f] : "foot", g.footfalls[f]);
  }
  out += fmt::format("  footfalls: {} ({} alternations); feet slid {:.2f} m; other bodies on the ground {:.2f} s\n",
                     steps.empty() ? "none" : steps, g.alternations, g.slip, g.non_foot_seconds);
  const double transport = w.distance > 0.0 ? g.energy / (r.mass * kGravity * w.distance) : 0.0;
  out += fmt::format("  energy: {:.0f} J of motor work, cost of transport {:.3g}\n", g.energy, transport);
  if (!r.goal_misses.empty()) {
    out += fmt::format("  destinations: reached {} of {} (within {} m; at least {} needed)\n", r.goal_reached,
                       r.goal_misses.size(), r.goal_radius, r.goal_needed);
  }
  out += fmt::format("walking check ({} m in {} s, upright, stepping): {}\n", c.distance, c.seconds,
                     r.walk.failures.empty() ? "passed" : "FAILED");
  for (const std::string& f : r.walk.failures) out += "  - " + f + "\n";
  out += fmt::format("robustness: {} of {} perturbed starts passed (at least {} needed)", r.passed_starts(),
                     r.starts.size(), r.passes_needed);
  if (r.long_run) {
    const EpisodeResult& l = r.long_walk.result;
    out += fmt::format("; {:.3g} s episode: {}", c.long_seconds,
                       l.fell || l.blew_up ? fmt::format("fell at {:.2f} s", l.seconds)
                                           : fmt::format("did not fall, {:.2f} m", l.distance));
  }
  out += "\n";
  out += r.walks()     ? "verdict: it walks\n"
         : r.overfit() ? "verdict: OVERFIT: it walks only from the start it was evolved on\n"
                       : "verdict: it does not walk\n";
  return out;
}

std::string gait_report_json(const GaitReport& r) {
  nlohmann::json starts = nlohmann::json::array();
  for (const CheckedEpisode& e : r.starts) starts.push_back(episode_json(e, r.feet, r.mass));
  nlohmann::json j = {{"walks", r.walks()},
                      {"passes", r.passes()},
                      {"overfit", r.overfit()},
                      {"mass_kg", r.mass},
                      {"walk", episode_json(r.walk, r.feet, r.mass)},
                      {"perturbed_starts", starts},
                      {"perturbed_starts_passed", r.passed_starts()},
                      {"perturbed_starts_needed", r.passes_needed}};
  if (r.long_run) j["long"] = episode_json(r.long_walk, r.feet, r.mass);
  if (!r.goal_misses.empty()) {
    j["goal"] = {{"misses_m", r.goal_misses},
                 {"reached", r.goal_reached},
                 {"needed", r.goal_needed},
                 {"radius_m", r.goal_radius}};
  }
  return j.dump();
}

}  // namespace evo::sim
