# Paper Table 1: "Help lift the box onto the cutting board".
# The anchor (Gen3, right of the user) pinches the right wall of an open wooden crate at its rim;
# the complement is to lift the left side. Same object, linear motion straight up.
# World frame: the table-top centre is above the origin; the user sits at the south edge
# facing north (+y), so the user's right is +x (east) and left is -x (west).
name: box_lift
task: Help lift the box onto the cutting board

room:
  floor_size: [5.2, 4.8]
  obstacles:
    - {name: wall_north, kind: wall, geoms: [{shape: box, size: [5.2, 0.1, 2.5], pos: [0.0, 2.45, 1.25]}]}
    - {name: wall_south, kind: wall, geoms: [{shape: box, size: [5.2, 0.1, 2.5], pos: [0.0, -2.45, 1.25]}]}
    - {name: wall_east, kind: wall, geoms: [{shape: box, size: [0.1, 4.8, 2.5], pos: [2.65, 0.0, 1.25]}]}
    - {name: wall_west, kind: wall, geoms: [{shape: box, size: [0.1, 4.8, 2.5], pos: [-2.65, 0.0, 1.25]}]}
    - name: sofa
      kind: furniture
      variation: {yaw_deg: 0}     # against the north wall: it slides, never turns
      geoms:
        - {shape: box, size: [2.0, 0.9, 0.45], pos: [0.7, 1.95, 0.225], rgba: [0.35, 0.42, 0.55, 1]}
        - {shape: box, size: [2.0, 0.2, 0.85], pos: [0.7, 2.3, 0.425], rgba: [0.35, 0.42, 0.55, 1]}
    - {name: bookshelf, kind: furniture, variation: {yaw_deg: 0}, geoms: [{shape: box, size: [0.35, 1.0, 1.8], pos: [2.42, -0.4, 0.9]}]}
    - {name: sideboard, kind: furniture, variation: {yaw_deg: 0}, geoms: [{shape: box, size: [1.2, 0.45, 0.9], pos: [1.7, -2.15, 0.45]}]}
    - {name: floor_lamp, kind: furniture, geoms: [{shape: cylinder, radius: 0.15, height: 1.6, pos: [-2.3, 2.1, 0.8]}]}

table:
  center: [0.0, 0.0]
  top_size: [1.2, 0.8]
  height: 0.75

wheelchair:
  pose: {xy: [0.0, -0.72], yaw_deg: 90}   # knees 0.12 m under the table's south edge

objects:
  - name: box
    description: an open wooden crate
    xy: [0.0, -0.12]
    rgba: [0.78, 0.60, 0.38, 1]
    parts:
      - name: bottom
        geoms: [{shape: box, size: [0.34, 0.24, 0.015], pos: [0, 0, 0.0075]}]
      - name: front_wall
        geoms: [{shape: box, size: [0.31, 0.015, 0.125], pos: [0, -0.1125, 0.0775]}]
      - name: back_wall
        geoms: [{shape: box, size: [0.31, 0.015, 0.125], pos: [0, 0.1125, 0.0775]}]
      - name: left_side
        geoms: [{shape: box, size: [0.015, 0.24, 0.125], pos: [-0.1625, 0, 0.0775]}]
      - name: right_side
        geoms: [{shape: box, size: [0.015, 0.24, 0.125], pos: [0.1625, 0, 0.0775]}]
  - name: cutting_board
    description: a wooden cutting board
    xy: [-0.05, 0.2]
    rgba: [0.86, 0.74, 0.52, 1]
    parts:
      - name: board
        geoms: [{shape: box, size: [0.40, 0.26, 0.02], pos: [0, 0, 0.01]}]
  - name: glass
    description: a water glass
    xy: [0.45, 0.22]
    rgba: [0.70, 0.85, 0.95, 1]
    parts:
      - name: body
        geoms: [{shape: cylinder, radius: 0.035, height: 0.12, pos: [0, 0, 0.06]}]

anchor_grasp:            # pinch the right wall 2.5 cm below its rim, from above
  object: box
  part: right_side
  point: [0, 0, 0.0375]
  approach: [0, 0, -1]
  closing: [1, 0, 0]

summon:                  # the edge of the living space, north-west of the table
  base: {xy: [-1.5, 0.9], yaw_deg: -31}
  look_at: table

ground_truth:
  mode: same_object
  target: {object: box, part: left_side, point: [-0.0075, 0, 0.04]}   # outer face, below the rim
  motion_type: linear
  linear: {vector: [0, 0, 1]}
  description: the left rim of the wooden crate, opposite the robot arm's grasp


task_motion:             # lift the box 15 cm; the anchor co-lifts its side
  name: lift
  carried: object
  anchor_follows: true
  segments:
    - {kind: translate, along: up, distance: 0.15, main: true}

variation:
  objects: {xy: 0.03, yaw_deg: 8}
  anchor_grasp: {point: 0.01, tilt_deg: 5, roll_deg: 10}
  summon: {xy: 0.1, yaw_deg: 5}
  table: {xy: 0.04, yaw_deg: 4}
  wheelchair: {xy: 0.04, yaw_deg: 4}
  furniture: {xy: 0.15, yaw_deg: 10}
