# A bar spinning about the vertical at 2 rad/s is lowered at 0.2 m/s into the upturned hand. The hand holds
# it by its lower part, 60 mm below its centre (a handle off the centre of mass), with its axis along the
# bar's, so it must turn with the bar and meet it spinning at 2 rad/s. Two markers on the bar's top and the
# stick's two on its axis give the OPTOTRAK its pose. The bar is a body of revolution: any turn of the grasp
# frame about the bar's axis grasps it, and the hand takes the one nearest its own rotation.
name: bar_spinning
description: >
  A 250 mm bar (40 mm thick) spinning at 2 rad/s about the vertical is lowered at 0.2 m/s; the hand meets it 60 mm below
  its centre on the plane z = 0.35 m with matched position, velocity, orientation and spin.
seed: 8
duration: 4.0
real_time_factor: 1.0
grasp_surface: plane:0,0,1,0.35
controller: geometric-quintic
object:
  shape: cylinder
  radius: 0.02
  length: 0.25
  mass: 0.15
  albedo: 1.0
  markers: [[0.02, 0.0, 0.1], [0.0, 0.02, 0.1]]
  grasp_frame: {xyz: [0.0, 0.0, -0.06], rotation: [0.0, 0.0, 0.0], symmetry: axial}
  motion:
    kind: conveyor
    start: [0.55, 0.15, 0.68]
    velocity: [0.0, 0.0, -0.4]
    end_time: 4.0
    turning: {angular_velocity: [0.0, 0.0, 2.0]}
