name: hand_held_3d
description: >
  The experiment of thesis 3.3: the ball on its stick is brought by hand, in 3D, with a little tremor,
  down through the horizontal grasp surface z = 0.2 m.
seed: 4
duration: 4.5
real_time_factor: 1.0
grasp_surface: plane:0,0,1,0.20
controller: geometric-quintic
object:
  shape: ball
  radius: 0.0508
  mass: 0.1
  albedo: 1.0
  motion:
    kind: sinusoid
    start: [0.45, 0.30, 0.65]
    velocity: [0.06, -0.10, -0.30]
    amplitude: [0.008, 0.008, 0.004]
    frequency: 3.0
    end_time: 3.0
