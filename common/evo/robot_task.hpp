// The settings of a robot task's worlds and episodes, as compile_job derives them from the spec's
// evo.v1.PhysicsSpec and evo.v1.WalkSpec. The fields' defaults and limits are their rules in the proto
// (spec_rules.hpp); code that takes these structs may assume they are within them.
#pragma once

#include <utility>
#include <vector>

#include "evo/v1/evo.pb.h"

namespace evo {

// ODE's two steppers.
enum class Stepper {
  kWorldStep,  // dWorldStep: the exact (Dantzig LCP) solver; deterministic
  kQuickStep,  // dWorldQuickStep: iterative, ~4x faster, but at 8 iterations the humanoid cannot stand
               // (docs/PHYSICS.md); deterministic only up to 8 iterations
};

// physics.stepper's names.
inline constexpr std::pair<const char*, Stepper> kStepperNames[] = {{"world-step", Stepper::kWorldStep},
                                                                    {"quick-step", Stepper::kQuickStep}};

// The physics settings of a world (evo.v1.PhysicsSpec, field for field).
struct PhysicsParams {
  double dt;                          // s per physics step
  Stepper stepper;                    //
  int quick_step_iterations;          // kQuickStep only
  double gravity;                     // m/s^2 along -z
  double world_erp;                   // joint error reduction per step
  double world_cfm;                   // joint constraint force mixing
  double stop_erp;                    // joint limit error reduction per step
  double stop_cfm;                    // joint limit softness
  double contact_soft_erp;            // ground contact error reduction
  double contact_soft_cfm;            // ground contact softness
  double friction;                    // Coulomb mu of every ground contact (pyramid, Approx1)
  double contact_max_correcting_vel;  // m/s at most that a contact pushes a body out
  double contact_surface_layer;       // m of penetration left uncorrected, so resting contacts persist
  int max_contacts;                   // contacts per geom against the ground (a box on a plane makes 4)
  double torque_scale;                // every motor's torque limit is this times the model's; 0: passive
};

// What an episode scores (walk.fitness).
enum class WalkFitness {
  kDistance,  // the paper's: the torso's forward distance up to a fall
  kWalking,   // FitnessTerms: distance while upright, upright time, energy, a fall
};
inline constexpr std::pair<const char*, WalkFitness> kWalkFitnessNames[] = {{"distance", WalkFitness::kDistance},
                                                                            {"walking", WalkFitness::kWalking}};

// What an action asks of its joint (walk.actuation).
enum class Actuation {
  kVelocity,  // the paper's: a x the joint's speed limit
  kPosition,  // an angle between the joint's limits (0: the initial pose), reached at position_gain
};
inline constexpr std::pair<const char*, Actuation> kActuationNames[] = {{"velocity", Actuation::kVelocity},
                                                                        {"position", Actuation::kPosition}};

// How an individual's episodes combine (walk.aggregate).
enum class Aggregate {
  kMean,   // their mean, summed in episode order
  kWorst,  // the lowest (NaN if any is NaN)
};
inline constexpr std::pair<const char*, Aggregate> kAggregateNames[] = {{"mean", Aggregate::kMean},
                                                                        {"worst", Aggregate::kWorst}};

// The weights of the walking fitness (evo.v1.FitnessTerms).
struct FitnessTerms {
  double distance;      // per m of D = min(torso's forward displacement, feet's + feet_lead)
  double survival;      // per upright second
  double energy;        // per J of motor work
  double fall_penalty;  // once, for a fall
  double feet_lead;     // m past the feet that the torso's distance counts
};

// How episodes start (evo.v1.Perturbation): joint angles and speeds uniform in +-joint_angle, +-joint_speed,
// and a horizontal push of push_speed at push_at s when push_speed > 0. All zero: the initial pose at rest.
struct StartNoise {
  double joint_angle;  // rad
  double joint_speed;  // rad/s
  double push_speed;   // m/s
  double push_at;      // s
};

// Upright: the torso above min_height_fraction of its initial height, and the cosine of its tilt at least
// min_uprightness (the cosine of the largest tilt allowed).
struct Upright {
  double min_height_fraction;
  double min_uprightness;
};

// The settings of a walking episode and of an individual's episodes (evo.v1.WalkSpec).
struct WalkParams {
  double seconds;               // simulated time limit, s
  int control_every;            // physics steps per controller step
  double fall_height_fraction;  // the distance fitness's fall: the torso below this times its initial height
  WalkFitness fitness;
  FitnessTerms terms;           // the walking fitness's weights
  Upright upright;              // the walking fitness's fall: leaving these bounds (the walking check's)
  int starts;                   // episodes per individual, each from its own start
  Aggregate aggregate;          // how they combine
  StartNoise start_noise;       // how the starts depart from the initial pose
  double clock_hz;              // the clock input's frequency; 0: no clock
  double action_smoothing;      // the fraction of the way actions move to the outputs each control step
  bool normalize_observations;  // whether sensors are normalised by their running statistics
  Actuation actuation;          // what an action asks of its joint
  double position_gain;         // position actuation: joint speed asked per radian to go, 1/s
};

// Normalised inputs are clipped to +-this many standard deviations.
inline constexpr float kObservationClip = 5.0f;

// How a controller's inputs are normalised (walk.normalize_observations): input i (the robot's sensors,
// then the goal task's) becomes clamp((x - mean[i]) * scale[i], -kObservationClip, kObservationClip);
// empty: the inputs as read.
struct ObservationNorm {
  std::vector<float> mean;   // [inputs normalised]
  std::vector<float> scale;  // [inputs normalised] 1 / standard deviation
};

// Controller inputs a clock adds after the others: sin and cos of 2 pi clock_hz t.
inline constexpr int kClockInputs = 2;

// What "it walks" means for a robot (evo.v1.WalkCheck).
struct WalkCheck {
  double distance;           // m to walk...
  double seconds;            // ...in this long
  Upright upright;           // throughout
  double max_foot_share;     // of the footfalls one foot may make
  double max_slip_fraction;  // of the distance the feet may slide
  int starts;                // robustness: perturbed starts...
  int passes;                // ...of which this many must pass
  double long_seconds;       // robustness: an episode this long that must not fall; 0: none
  StartNoise noise;          // of the perturbed starts
  int goal_trials;           // the goal task: destinations apart from evolution's...
  int goal_reached;          // ...of which the robot must reach this many...
  double goal_radius;        // ...ending this near them, m
};

// The episode params of `walk`, its unset fields at their defaults. `walk_params({})` is the default episode.
WalkParams walk_params(const v1::WalkSpec& walk);

// The walking check of `walk`, its unset fields at their defaults.
WalkCheck walk_check(const v1::WalkSpec& walk);

// The params of `physics`, its unset fields at their defaults. `physics_params({})` is the default world.
PhysicsParams physics_params(const v1::PhysicsSpec& physics);

}  // namespace evo
