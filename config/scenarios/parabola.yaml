name: parabola
description: >
  Thesis Fig 2.5 in 3D: the ball on its stick follows a parabola (reduced gravity, as moved by hand)
  and comes down through the horizontal grasp surface z = 0.30 m in front of the arm.
seed: 1
duration: 4.0
real_time_factor: 1.0
grasp_surface: plane:0,0,1,0.30
controller: geometric-quintic
object:
  shape: ball
  radius: 0.0508          # 4-inch ball
  mass: 0.1
  albedo: 1.0
  motion:
    kind: parabola
    start: [0.45, 0.05, 0.75]
    velocity: [0.05, 0.05, 0.30]
    acceleration: [0.0, 0.0, -1.0]
    end_time: 3.0
