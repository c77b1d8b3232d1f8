# A bottle tossed in front of the arm tumbles slowly (0.6 rad/s, 0.1 rev/s, end over end about x) as it
# rises and falls (reduced gravity, as a hand would move it); the hand meets it from below on the plane
# z = 0.32 m, holding it 50 mm below its centre with its axis along the bottle's, so it must tilt with the
# tumbling bottle and meet it at its tilt and tumble rate. Three markers near its shoulder and the stick's
# two on its axis give the OPTOTRAK its pose. A bottle is a body of revolution about its axis.
name: bottle_tumbling
description: >
  A 200 mm bottle tossed in front of the arm tumbles end over end at 0.6 rad/s (0.1 rev/s) as it comes
  down through the plane z = 0.32 m; the hand meets it 50 mm below its centre with matched position,
  velocity, tilt and tumble rate.
seed: 9
duration: 4.0
real_time_factor: 1.0
grasp_surface: plane:0,0,1,0.32
controller: geometric-quintic
object:
  shape: cylinder
  radius: 0.025
  length: 0.2
  mass: 0.2
  albedo: 1.0
  markers: [[0.025, 0.0, 0.07], [0.0, 0.025, 0.07], [-0.025, 0.0, 0.07]]
  grasp_frame: {xyz: [0.0, 0.0, -0.05], rotation: [0.0, 0.0, 0.0], symmetry: axial}
  motion:
    kind: parabola
    start: [0.52, 0.15, 0.62]
    velocity: [0.02, 0.0, 0.3]
    acceleration: [0.0, 0.0, -1.0]
    end_time: 4.0
    turning: {rotation: [-0.5, 0.0, 0.0], angular_velocity: [0.6, 0.0, 0.0]}
