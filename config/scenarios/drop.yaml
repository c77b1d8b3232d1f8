name: drop
description: >
  A ball released from rest 0.3 m above the grasp surface z = 0.30 m falls freely into the hand
  (the quintic's B matrix is singular for an object starting at rest: its least-norm form is used).
seed: 6
duration: 3.0
real_time_factor: 1.0
grasp_surface: plane:0,0,1,0.30
controller: geometric-quintic
object:
  shape: ball
  radius: 0.0508
  mass: 0.1
  albedo: 1.0
  motion:
    kind: drop
    start: [0.56, 0.14, 0.60]
    release_time: 0.6
