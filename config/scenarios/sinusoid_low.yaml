name: sinusoid_low
description: >
  Thesis Fig 2.6 in 3D, low frequency: the ball comes down at 0.3 m/s with a 1 Hz, 5 cm sideways
  oscillation and is grasped on the horizontal surface z = 0.30 m.
seed: 2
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
    amplitude: [0.05, 0.0, 0.0]
    frequency: 1.0
    end_time: 3.0
