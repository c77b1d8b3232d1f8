# A box on the conveyor turns 90 deg about the vertical as it comes: it rides along -y at 0.2 m/s and
# turns from -51.6 deg at 0.6 rad/s (t = 0.5 s to 3.12 s), so it is square at t = 2.0 s, still turning,
# where its centre crosses the grasp plane. Four markers on its top face let the OPTOTRAK see its pose.
#
# The three-finger hand holds a cube by a corner: with the hand's axis along a body diagonal the cube has
# the hand's own three-fold symmetry and each finger closes on one face (held at the grasp point within
# 0.1 mm; face-on, two fingers meet edges first and the third shoves the cube 60 mm out of place). The
# grasp frame puts the hand's axis on the diagonal (-1, 1, 1) / sqrt 3, which points up, back and towards
# the oncoming box at contact, and the grasp plane is normal to it through the box's centre at t = 2.0 s. The cube looks
# the same turned by 120 deg about that diagonal (symmetry: 3): the hand takes the copy it reaches with
# the least turn of its wrist.
name: box_conveyor
description: >
  A 70 mm box on a conveyor at 0.2 m/s along -y turns 90 deg about the vertical as it comes; the hand
  meets it corner-on and matches its position, velocity, orientation and angular velocity (0.6 rad/s).
seed: 7
duration: 4.5
real_time_factor: 1.0
grasp_surface: plane:-0.577350,0.577350,0.577350,-0.075056
controller: geometric-quintic
object:
  shape: box
  size: [0.07, 0.07, 0.07]
  mass: 0.1
  albedo: 1.0
  markers: [[0.025, 0.025, 0.035], [-0.025, 0.025, 0.035], [0.025, -0.025, 0.035], [-0.025, -0.025, 0.035]]
  # hand axis (z) along the body diagonal (-1, 1, 1) / sqrt 3, hand x along (0, 1, -1) / sqrt 2
  grasp_frame: {xyz: [0.0, 0.0, 0.0], rotation: [-1.083116, 0.142595, 1.674353], symmetry: 3}
  motion:
    kind: conveyor
    start: [0.53, 0.45, 0.35]
    velocity: [0.0, -0.2, 0.0]
    end_time: 4.5
    turning: {rotation: [0.0, 0.0, -0.9], angular_velocity: [0.0, 0.0, 0.6], start_time: 0.5, duration: 2.618}
