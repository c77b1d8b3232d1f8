# A conveyor belt in front of the arm: the ball rides along -y at 0.16 m/s and crosses the vertical grasp
# plane y = 0.05 m (s = y - 0.05 > 0 before the crossing). The hand turns its opening from up to +y, towards
# the oncoming ball, during the approach and meets it with matched velocity. (The first version crossed the
# plane x = 0.40 m with the wrist at the edge of the arm's reach and was never grasped.)
name: conveyor
description: >
  A ball on a conveyor moving at 0.16 m/s along -y crosses the vertical grasp plane y = 0.05 m in front of
  the arm; the hand turns towards it and meets it there with matched velocity.
seed: 5
duration: 5.5
real_time_factor: 1.0
grasp_surface: plane:0,1,0,0.05
controller: geometric-quintic
object:
  shape: ball
  radius: 0.0508
  mass: 0.1
  albedo: 1.0
  motion:
    kind: conveyor
    start: [0.53, 0.45, 0.35]
    velocity: [0.0, -0.16, 0.0]
    end_time: 5.0
