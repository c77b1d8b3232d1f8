# A ball on a stick walks a DGBench-style radiused random walk in the horizontal plane z = 0.45 m,
# 0.15 m above the upturned hand: 30 direction changes 50 mm apart, 10 mm corners, within +-140 mm of
# (0.55, 0.10), at 150 mm/s. It never moves towards the hand, so a grasp plane that rests would never be
# reached: the approach brings the plane up from the hand's grasp point at 0.15 m/s (0.7 or 0.5 of that
# when the start checks find the faster hand path infeasible), and the geometric map meets the ball where
# the rising plane reaches it. The walk's points were drawn by geograsp_evaluation.benchmark_paths
# (planar_walk, seed 4), as the planar-walk evaluation families draw theirs.
name: planar_walk
description: >
  A ball on a stick walks a radiused random walk at 150 mm/s in a plane 0.15 m above the hand; the
  hand brings the grasp plane up to it and meets it with matched position and velocity.
seed: 4
duration: 11.0
real_time_factor: 1.0
grasp_surface: plane:0,0,1,0.30
controller: geometric-quintic
approach:
  speed: 0.15        # m/s the grasp plane rises at, once the grasp starts
  start: hand        # from the hand's grasp point (surface: from where grasp_surface puts it)
  slowdowns: [1.0, 0.7, 0.5]
object:
  shape: ball
  radius: 0.0508
  mass: 0.1
  albedo: 1.0
  motion:
    kind: waypoints
    speed: 0.15
    corner_radius: 0.01
    start_time: 0.3
    points:
      - [0.550000, 0.100000, 0.45]
      - [0.596834, 0.082490, 0.45]
      - [0.624977, 0.123817, 0.45]
      - [0.629649, 0.173599, 0.45]
      - [0.679613, 0.171705, 0.45]
      - [0.662201, 0.124834, 0.45]
      - [0.678329, 0.077507, 0.45]
      - [0.629154, 0.086555, 0.45]
      - [0.618571, 0.135422, 0.45]
      - [0.574842, 0.111179, 0.45]
      - [0.574557, 0.061180, 0.45]
      - [0.614876, 0.090749, 0.45]
      - [0.627139, 0.139222, 0.45]
      - [0.676192, 0.129535, 0.45]
      - [0.657028, 0.175717, 0.45]
      - [0.607383, 0.169766, 0.45]
      - [0.641021, 0.132772, 0.45]
      - [0.627060, 0.084761, 0.45]
      - [0.577161, 0.087938, 0.45]
      - [0.574444, 0.038012, 0.45]
      - [0.623816, 0.030110, 0.45]
      - [0.661910, 0.062496, 0.45]
      - [0.641208, 0.108009, 0.45]
      - [0.688157, 0.125209, 0.45]
      - [0.651361, 0.159062, 0.45]
      - [0.604210, 0.142423, 0.45]
      - [0.568276, 0.107656, 0.45]
      - [0.556691, 0.156296, 0.45]
      - [0.515058, 0.128607, 0.45]
      - [0.509814, 0.078882, 0.45]
      - [0.464759, 0.057203, 0.45]
      - [0.474533, 0.106238, 0.45]
