// Replay: re-simulates a champion file outside any service, checks that it reproduces its recorded fitness
// bit for bit, and keeps the motion of its first episode for a trajectory file or a 3D view.
//
// Trajectory format (CSV, one row per body per frame; frame 0 is the initial pose, then
// one frame per physics step):
//   step,time,body,x,y,z,qw,qx,qy,qz
//   step: physics steps so far; time: s; body: the robot file's body name;
//   x,y,z: body centre in the world frame, m (z up); qw..qz: orientation, body to world.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "evo/champion.hpp"
#include "evo/job_spec.hpp"
#include "evo/status.hpp"
#include "sim/gait_report.hpp"

namespace evo {

// The motion of one episode: every body's pose and every foot's ground contact, frame by frame.
struct Trajectory {
  static constexpr int kPoseValues = 7;  // x, y, z, qw, qx, qy, qz
  int bodies = 0;
  int feet = 0;
  double dt = 0.0;                     // simulated seconds between frames
  std::vector<std::int64_t> steps;     // physics steps so far, per frame
  std::vector<double> poses;           // frame-major: bodies x kPoseValues per frame, as the CSV's columns
  std::vector<std::uint8_t> contacts;  // frame-major: feet per frame, 1 touching the ground

  std::int64_t frames() const { return static_cast<std::int64_t>(steps.size()); }
  // Simulated seconds at a frame, as RobotWorld::time() reckons them.
  double time(std::int64_t frame) const { return static_cast<double>(steps[frame]) * dt; }
  const double* pose(std::int64_t frame, int body) const {
    return poses.data() + (frame * bodies + body) * kPoseValues;
  }
};

// What a replay found.
struct ReplayResult {
  JobModel model;                       // the champion's job, compiled: what was replayed
  float fitness;                        // recomputed now
  bool identical;                       // same bits as the recorded fitness
  std::optional<Trajectory> motion;     // robot tasks: the first episode's motion
  std::optional<sim::GaitReport> gait;  // robot tasks: the gait report (sim/gait_report.hpp)
  std::optional<Destination> goal;      // the goal task: the first episode's destination, world frame, m
};

// Re-evaluates the champion's genome on its job's task: the episodes of the generation that bred it, with the
// input normalisation it was bred with; a robot champion's first episode is kept as its motion and its gait
// report is made.
Expected<ReplayResult> replay_champion(const ChampionRecord& champion);

// Writes a motion as the trajectory CSV above, atomically (evo::write_file_atomically).
Status write_trajectory_csv(const RobotModel& robot, const Trajectory& motion, const std::string& path);

// The replay as one JSON object for the 3D view (client/dashboard): the robot's bodies (name, shape, foot or
// not), the motion (frame dt, poses, contacts), the goal, the gait report and the fitness.
std::string replay_scene_json(const ChampionRecord& champion, const ReplayResult& replay);

}  // namespace evo
