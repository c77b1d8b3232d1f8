name: conveyor
description: >
  A ball on a conveyor moving at 0.15 m/s along +x crosses the vertical grasp plane x = 0.40 m
  (s = 0.40 - x > 0 before the crossing); the hand turns its opening towards the ball and meets it there
  with matched velocity.
seed: 5
duration: 5.0
real_time_factor: 1.0
grasp_surface: plane:-1,0,0,-0.40
controller: geometric-quintic
object:
  shape: ball
  radius: 0.0508
  mass: 0.1
  albedo: 1.0
  motion:
    kind: conveyor
    start: [0.0, 0.05, 0.50]
    velocity: [0.15, 0.0, 0.0]
    end_time: 4.5
