# The paper's humanoid (section 3.2, Table 2): 12 bodies, 11 joints, 15 degrees of freedom.
# Format: docs/ROBOTS.md. Units SI (m, kg, rad, N m, rad/s); world frame z up, ground plane
# z = 0, robot facing +x, its left side at +y. Positions, anchors and axes are world coordinates
# of the initial pose: standing upright, arms hanging, feet flat on the ground.
#
# Table 2 gives sizes as width x depth x height; a box here takes its edges along x (depth),
# y (width) and z (height), so the torso's 0.9 x 0.25 x 1.0 is written "box 0.25 0.9 1.0" and
# the foot's 0.4 x 0.5 x 0.1 "box 0.5 0.4 0.1" (0.5 m long, 0.4 m wide). For the capped
# cylinders Table 2 gives three numbers (arm 0.14 x 0.25 x 0.44, thigh and shank 0.20 x 0.25 x
# 0.7); we read the first as the diameter and the last as the cylinder length between the cap
# centres, where the joints sit. The middle 0.25 (the torso's depth) has no meaning for a
# capsule. The paper gives no masses: ours are rough human proportions of a 73 kg total.
#
# Heights (z) from the ground up: foot 0 to 0.1; ankle 0.2; knee 0.9; hip 1.6 (torso bottom);
# torso top 2.6 (neck); head centre 2.788; shoulder 2.5; elbow 2.06; wrist 1.62.
# Joint angles are 0 in this pose; a positive angle turns the child about the axis by the
# right-hand rule. About +y (pitch), positive swings a hanging limb backwards: hips flex
# forwards with negative angles, knees bend with positive ones, elbows with negative ones.
# Motor torque limits are per DOF (N m); every motor keeps the default speed limit, 10 rad/s.

robot humanoid
torso torso

# name        shape                                        mass (kg)  centre (m)
body torso    box 0.25 0.9 1.0                              mass 32    at 0 0 2.1
body head     sphere 0.188                                  mass 5     at 0 0 2.788
body uarm_l   capsule radius 0.07 length 0.44 axis z        mass 2.5   at 0 0.52 2.28
body uarm_r   capsule radius 0.07 length 0.44 axis z        mass 2.5   at 0 -0.52 2.28
body larm_l   capsule radius 0.07 length 0.44 axis z        mass 2     at 0 0.52 1.84
body larm_r   capsule radius 0.07 length 0.44 axis z        mass 2     at 0 -0.52 1.84
body thigh_l  capsule radius 0.1 length 0.7 axis z          mass 7.5   at 0 0.25 1.25
body thigh_r  capsule radius 0.1 length 0.7 axis z          mass 7.5   at 0 -0.25 1.25
body shank_l  capsule radius 0.1 length 0.7 axis z          mass 4     at 0 0.25 0.55
body shank_r  capsule radius 0.1 length 0.7 axis z          mass 4     at 0 -0.25 0.55
# feet reach 0.3 m ahead of the ankle and 0.2 m behind it
body foot_l   box 0.5 0.4 0.1                               mass 2     at 0.05 0.25 0.05
body foot_r   box 0.5 0.4 0.1                               mass 2     at 0.05 -0.25 0.05

# neck: nodding only (1 DOF)
joint neck hinge torso head anchor 0 0 2.6 axis 0 1 0 limits -0.5 0.5 torque 15

# shoulders (2 DOF each): swing about y (negative: forwards), then raise sideways about an
# outward-turning x axis (+x on the left, -x on the right, so that positive lifts the arm out)
joint shoulder_l universal torso uarm_l anchor 0 0.52 2.5 axes 0 1 0 1 0 0 limits -2.0 1.0 -0.2 1.5 torque 60 40
joint shoulder_r universal torso uarm_r anchor 0 -0.52 2.5 axes 0 1 0 -1 0 0 limits -2.0 1.0 -0.2 1.5 torque 60 40

# elbows: flex forwards with negative angles (1 DOF each)
joint elbow_l hinge uarm_l larm_l anchor 0 0.52 2.06 axis 0 1 0 limits -2.5 0.05 torque 40
joint elbow_r hinge uarm_r larm_r anchor 0 -0.52 2.06 axis 0 1 0 limits -2.5 0.05 torque 40

# hips (2 DOF each): flex about y (negative: leg forwards), then spread sideways about an
# outward-turning x axis; the strongest motors, with the knees
joint hip_l universal torso thigh_l anchor 0 0.25 1.6 axes 0 1 0 1 0 0 limits -1.6 0.5 -0.3 0.6 torque 200 150
joint hip_r universal torso thigh_r anchor 0 -0.25 1.6 axes 0 1 0 -1 0 0 limits -1.6 0.5 -0.3 0.6 torque 200 150

# knees: bend with positive angles, barely hyperextend (1 DOF each)
joint knee_l hinge thigh_l shank_l anchor 0 0.25 0.9 axis 0 1 0 limits -0.05 2.4 torque 200
joint knee_r hinge thigh_r shank_r anchor 0 -0.25 0.9 axis 0 1 0 limits -0.05 2.4 torque 200

# ankles: pitch only (1 DOF each), at the centre of the shank's lower cap
joint ankle_l hinge shank_l foot_l anchor 0 0.25 0.2 axis 0 1 0 limits -0.8 0.8 torque 120
joint ankle_r hinge shank_r foot_r anchor 0 -0.25 0.2 axis 0 1 0 limits -0.8 0.8 torque 120

# ground contact is sensed on the feet
foot foot_l foot_r
