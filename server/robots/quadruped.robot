# A small quadruped: a box torso on four two-segment legs; 9 bodies, 8 hinges, 8 degrees of
# freedom. Statically stable, so a controller has something to learn before balance matters.
# Format: docs/ROBOTS.md. World frame z up, ground plane z = 0, facing +x, left side at +y.
#
# Each leg: a hip hinge at the torso's mid-height and a knee hinge, both pitching about y.
# The shanks' lower caps touch the ground (their lowest points are at z = 0) and are the feet.
# Heights: shank tip 0; knee 0.34; hip 0.64 (torso centre). Total mass 16 kg.

robot quadruped

# the first body is the torso when no torso statement names one
body torso      box 0.8 0.3 0.15                          mass 10   at 0 0 0.64
body thigh_fl   capsule radius 0.05 length 0.3 axis z     mass 1    at 0.3 0.2 0.49
body thigh_fr   capsule radius 0.05 length 0.3 axis z     mass 1    at 0.3 -0.2 0.49
body thigh_hl   capsule radius 0.05 length 0.3 axis z     mass 1    at -0.3 0.2 0.49
body thigh_hr   capsule radius 0.05 length 0.3 axis z     mass 1    at -0.3 -0.2 0.49
body shank_fl   capsule radius 0.04 length 0.3            mass 0.5  at 0.3 0.2 0.19
body shank_fr   capsule radius 0.04 length 0.3            mass 0.5  at 0.3 -0.2 0.19
body shank_hl   capsule radius 0.04 length 0.3            mass 0.5  at -0.3 0.2 0.19
body shank_hr   capsule radius 0.04 length 0.3            mass 0.5  at -0.3 -0.2 0.19

# hips: negative swings the leg forwards
joint hip_fl hinge torso thigh_fl anchor 0.3 0.2 0.64 axis 0 1 0 limits -1.0 1.0 torque 30 speed 8
joint hip_fr hinge torso thigh_fr anchor 0.3 -0.2 0.64 axis 0 1 0 limits -1.0 1.0 torque 30 speed 8
joint hip_hl hinge torso thigh_hl anchor -0.3 0.2 0.64 axis 0 1 0 limits -1.0 1.0 torque 30 speed 8
joint hip_hr hinge torso thigh_hr anchor -0.3 -0.2 0.64 axis 0 1 0 limits -1.0 1.0 torque 30 speed 8

# knees bend either way
joint knee_fl hinge thigh_fl shank_fl anchor 0.3 0.2 0.34 axis 0 1 0 limits -1.5 1.5 torque 20 speed 8
joint knee_fr hinge thigh_fr shank_fr anchor 0.3 -0.2 0.34 axis 0 1 0 limits -1.5 1.5 torque 20 speed 8
joint knee_hl hinge thigh_hl shank_hl anchor -0.3 0.2 0.34 axis 0 1 0 limits -1.5 1.5 torque 20 speed 8
joint knee_hr hinge thigh_hr shank_hr anchor -0.3 -0.2 0.34 axis 0 1 0 limits -1.5 1.5 torque 20 speed 8

foot shank_fl shank_fr shank_hl shank_hr
