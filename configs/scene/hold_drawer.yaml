# An everyday bimanual task (issue 11): holding a small chest still while its drawer is pulled open.
# The anchor holds the carry handle on top of a tea chest; the complement is to grasp the drawer's
# bar handle (the drawer faces west, away from the user's right) and pull the drawer 12 cm out:
# a horizontal linear motion of one part only (the chest stays where the anchor holds it).
# World frame as in box_lift.yaml: the user sits at the south edge facing north (+y).
name: hold_drawer
task: Help pull the drawer of the tea chest open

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
  - name: chest
    description: a wooden tea chest with one drawer and a carry handle
    xy: [-0.12, -0.02]
    rgba: [0.55, 0.36, 0.22, 1]
    parts:
      - name: body
        geoms: [{shape: box, size: [0.24, 0.26, 0.15], pos: [0.02, 0, 0.075]}]
      - name: drawer              # the bar handle first: the part frame is at its centre
        geoms:
          - {shape: capsule, radius: 0.01, length: 0.10, pos: [-0.14, 0, 0.085], rpy_deg: [90, 0, 0], rgba: [0.75, 0.7, 0.55, 1]}
          - {shape: box, size: [0.03, 0.01, 0.01], pos: [-0.125, 0.04, 0.085], rgba: [0.75, 0.7, 0.55, 1]}
          - {shape: box, size: [0.03, 0.01, 0.01], pos: [-0.125, -0.04, 0.085], rgba: [0.75, 0.7, 0.55, 1]}
          - {shape: box, size: [0.015, 0.22, 0.11], pos: [-0.1075, 0, 0.075], rgba: [0.62, 0.42, 0.26, 1]}
      - name: carry_handle
        geoms:
          - {shape: capsule, radius: 0.011, length: 0.12, pos: [0.08, 0, 0.185], rpy_deg: [90, 0, 0], rgba: [0.2, 0.2, 0.2, 1]}
          - {shape: box, size: [0.015, 0.015, 0.03], pos: [0.08, 0.055, 0.165], rgba: [0.2, 0.2, 0.2, 1]}
          - {shape: box, size: [0.015, 0.015, 0.03], pos: [0.08, -0.055, 0.165], rgba: [0.2, 0.2, 0.2, 1]}
  - name: teapot
    description: a round teapot
    xy: [0.33, 0.22]
    rgba: [0.9, 0.9, 0.85, 1]
    parts:
      - name: body
        geoms: [{shape: cylinder, radius: 0.07, height: 0.13, pos: [0, 0, 0.065]}]
  - name: cup
    description: a tea cup
    xy: [0.42, -0.15]
    rgba: [0.85, 0.3, 0.25, 1]
    parts:
      - name: bottom
        geoms: [{shape: cylinder, radius: 0.035, height: 0.006, pos: [0, 0, 0.003]}]
      - name: wall
        geoms: [{shape: tube, radius: 0.035, thickness: 0.004, height: 0.07, pos: [0, 0, 0.041]}]

anchor_grasp:            # the carry handle on top, from above; fingers across it
  object: chest
  part: carry_handle
  approach: [0, 0, -1]
  closing: [1, 0, 0]

summon:
  base: {xy: [-1.5, 0.9], yaw_deg: -31}
  look_at: table

ground_truth:
  mode: same_object
  target: {object: chest, part: drawer}          # the bar handle's centre
  motion_type: linear
  linear: {vector: [-1, 0, 0], frame: chest}     # out of the chest, along its drawer
  description: the brass bar handle of the tea chest's drawer

task_motion:             # pull only the drawer 12 cm out along its runners; the anchor holds the chest
  name: pull_drawer
  carried: part
  segments:
    - {kind: translate, along: linear, distance: 0.12, main: true}

variation:
  objects: {xy: 0.03, yaw_deg: 8}
  anchor_grasp: {point: 0.01, tilt_deg: 5, roll_deg: 10}
  summon: {xy: 0.1, yaw_deg: 5}
  table: {xy: 0.04, yaw_deg: 4}
  wheelchair: {xy: 0.04, yaw_deg: 4}
  furniture: {xy: 0.15, yaw_deg: 10}
