name: csv_replay
description: >
  Replay of a recorded hand-held approach (t,x,y,z in the base frame; velocities and accelerations are
  derived from the samples) down through the grasp surface z = 0.30 m.
seed: 7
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
    kind: csv
    file: csv/hand_held_approach.csv
