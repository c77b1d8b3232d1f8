name: sinusoid_high
description: >
  Thesis Fig 2.6 in 3D, high frequency: the ball comes down at 0.3 m/s with a 4 Hz, 1.5 cm sideways
  oscillation and is grasped on the horizontal surface z = 0.30 m.
seed: 3
duration: 4.0
real_time_factor: 1.0
grasp_surface: plane:0,0,1,0.30
controller: geometric-quintic
object:
  shape: ball
  radius: 0.0508
  mass: 0.1
  albedo: 1.0
  motion:
    kind: sinusoid
    start: [0.55, 0.15, 0.75]
    velocity: [0.0, 0.0, -0.3]
    amplitude: [0.015, 0.0, 0.0]
    frequency: 4.0
    end_time: 3.0
