#include "sim/replay.hpp"

#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "evo/atomic_file.hpp"
#include "sim/episode_plan.hpp"
#include "sim/world.hpp"
#include "tasks/analytic.hpp"

namespace evo {
namespace {

// The 3D view plays at most this many frames per simulated second: finer motion is not seen.
constexpr double kViewFramesPerSecond = 60.0;
// Positions and orientations in the view's JSON are rounded to this many decimals (0.1 mm).
constexpr double kViewRounding = 1e4;

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

double rounded(double v) { return std::round(v * kViewRounding) / kViewRounding; }

const char* shape_name(ShapeKind kind) {
  switch (kind) {
    case ShapeKind::kSphere:
      return "sphere";
    case ShapeKind::kBox:
      return "box";
    case ShapeKind::kCapsule:
      return "capsule";
  }
  return "sphere";
}

// Runs the champion's episodes again (those of the generation that bred it), keeping the first episode's motion;
// returns the fitness.
Expected<float> replay_robot(const JobModel& m, const ChampionRecord& champion, Trajectory& motion) {
  auto world = sim::RobotWorld::create(*m.robot, m.physics);
  if (!world) return world.status();
  motion.bodies = world->body_count();
  motion.feet = world->foot_count();
  motion.dt = m.physics.dt;
  sim::EpisodeScratch scratch;
  const sim::StepObserver observe = [&](const sim::RobotWorld& w) {
    motion.steps.push_back(w.step_count());
    for (int b = 0; b < w.body_count(); ++b) {
      const sim::BodyState s = w.body_state(b);
      motion.poses.insert(motion.poses.end(), {s.position.x, s.position.y, s.position.z, s.orientation.w,
                                               s.orientation.x, s.orientation.y, s.orientation.z});
    }
    for (int f = 0; f < w.foot_count(); ++f) motion.contacts.push_back(w.foot_contact(f) ? 1 : 0);
  };
  const sim::EpisodePlan plan(m, champion.generation);
  return sim::evaluate_genome(*world, m.controller, champion.genes.data(), plan, &champion.norm, scratch, observe);
}

}  // namespace

Expected<ReplayResult> replay_champion(const ChampionRecord& champion) {
  auto compiled = compile_job(champion.spec);
  if (!compiled) return compiled.status();
  ReplayResult r{};
  r.model = std::move(*compiled);
  const JobModel& m = r.model;
  if (m.kind == TaskKind::kAnalytic) {
    const int row = 0;
    const tasks::GenomeBatch batch{champion.genes.data(), m.length, m.length, &row, 1};
    ThreadPool calling_thread(1);  // one genome: never starts a thread
    tasks::evaluate_analytic_ref(m.task, batch, &r.fitness, calling_thread);
  } else {
    // the episode and the gait report on this thread (a caller's thread that uses ODE already keeps its guard)
    std::optional<sim::ThreadPhysics> physics;
    EVO_RETURN_IF_ERROR(sim::use_ode_on_this_thread(physics));
    Trajectory motion;
    auto episode = replay_robot(m, champion, motion);
    if (!episode) return episode.status();
    r.fitness = *episode;
    if (!m.destinations.empty() && motion.frames() > 0) {
      const double* torso = motion.pose(0, m.robot->torso);
      r.goal = Destination{torso[0] + m.destinations.front().x, torso[1] + m.destinations.front().y};
    }
    r.motion = std::move(motion);
    auto gait = sim::gait_report(m, champion.genes, champion.norm);
    if (!gait) return gait.status();
    r.gait = std::move(*gait);
  }
  r.identical = same_bits(r.fitness, champion.fitness);
  return r;
}

Status write_trajectory_csv(const RobotModel& robot, const Trajectory& motion, const std::string& path) {
  fmt::memory_buffer out;
  fmt::format_to(std::back_inserter(out), "step,time,body,x,y,z,qw,qx,qy,qz\n");
  for (std::int64_t f = 0; f < motion.frames(); ++f) {
    const double time = motion.time(f);
    for (int b = 0; b < motion.bodies; ++b) {
      const double* p = motion.pose(f, b);
      fmt::format_to(std::back_inserter(out), "{},{:.6f},{},{},{},{},{},{},{},{}\n", motion.steps[f], time,
                     robot.bodies[b].name, p[0], p[1], p[2], p[3], p[4], p[5], p[6]);
    }
  }
  return write_file_atomically(path, std::string_view(out.data(), out.size()));
}

std::string replay_scene_json(const ChampionRecord& champion, const ReplayResult& replay) {
  const JobModel& model = replay.model;
  using nlohmann::json;
  json scene = {{"format", "evo.replay"},
                {"version", 1},
                {"task", champion.spec.task()},
                {"job_id", champion.job_id},
                {"generation", champion.generation},
                {"fitness", champion.fitness},
                {"replayed_fitness", replay.fitness},
                {"identical", replay.identical}};
  if (!replay.motion) return scene.dump();
  const RobotModel& robot = *model.robot;
  const Trajectory& motion = *replay.motion;
  json bodies = json::array();
  for (std::size_t b = 0; b < robot.bodies.size(); ++b) {
    const Shape& s = robot.bodies[b].shape;
    json body = {{"name", robot.bodies[b].name}, {"shape", shape_name(s.kind)}};
    if (s.kind == ShapeKind::kBox) body["size"] = {s.size.x, s.size.y, s.size.z};
    if (s.kind != ShapeKind::kBox) body["radius"] = s.radius;
    if (s.kind == ShapeKind::kCapsule) {
      body["length"] = s.length;
      body["axis"] = s.axis;
    }
    body["foot"] = std::find(robot.feet.begin(), robot.feet.end(), static_cast<int>(b)) != robot.feet.end();
    bodies.push_back(std::move(body));
  }
  // frames at most kViewFramesPerSecond apart, always the last one
  const std::int64_t stride = std::max<std::int64_t>(1, std::llround(1.0 / (kViewFramesPerSecond * motion.dt)));
  std::vector<std::int64_t> shown;
  for (std::int64_t f = 0; f < motion.frames(); f += stride) shown.push_back(f);
  if (!shown.empty() && shown.back() != motion.frames() - 1) shown.push_back(motion.frames() - 1);
  json times = json::array();
  json poses = json::array();
  for (const std::int64_t f : shown) {
    times.push_back(rounded(motion.time(f)));
    for (int b = 0; b < motion.bodies; ++b)
      for (int v = 0; v < Trajectory::kPoseValues; ++v) poses.push_back(rounded(motion.pose(f, b)[v]));
  }
  // a footfall: a foot's contact beginning, at every physics step (not only the frames shown)
  json footfalls = json::array();
  for (std::int64_t f = 0; f < motion.frames(); ++f) {
    for (int foot = 0; foot < motion.feet; ++foot) {
      const bool down = motion.contacts[f * motion.feet + foot] != 0;
      const bool was_down = f > 0 && motion.contacts[(f - 1) * motion.feet + foot] != 0;
      if (!down || was_down) continue;
      const double* p = motion.pose(f, robot.feet[foot]);
      footfalls.push_back(
          {{"foot", foot}, {"time", rounded(motion.time(f))}, {"x", rounded(p[0])}, {"y", rounded(p[1])}});
    }
  }
  scene["robot"] = {{"name", robot.name}, {"bodies", bodies}, {"torso", robot.torso}, {"feet", robot.feet}};
  scene["motion"] = {{"times", times}, {"poses", poses}, {"footfalls", footfalls}};
  if (replay.goal) scene["goal"] = {replay.goal->x, replay.goal->y};
  if (replay.gait) {
    scene["gait"] = json::parse(sim::gait_report_json(*replay.gait));
    scene["gait_text"] = sim::gait_report_text(*replay.gait, model.check);
  }
  return scene.dump();
}

}  // namespace evo
