# Paper Table 1: "Help stir the pot with the whisk".
# The anchor holds the saucepan's handle (pointing right, toward the anchor); the complement is
# to grasp the whisk lying on the table, whose orientation varies with the seed (any yaw), and
# stir: a rotation about the vertical with the whisk moved to the pot. Different objects.
# World frame as in box_lift.yaml: the user sits at the south edge facing north (+y).
name: stir_pot
task: Help stir the pot with the whisk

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
  - name: pot
    description: a steel saucepan with a long handle
    xy: [0.05, -0.05]
    rgba: [0.72, 0.73, 0.76, 1]
    parts:
      - name: bottom
        geoms: [{shape: cylinder, radius: 0.11, height: 0.01, pos: [0, 0, 0.005]}]
      - name: wall
        geoms: [{shape: tube, radius: 0.11, thickness: 0.005, height: 0.13, pos: [0, 0, 0.075]}]
      - name: handle
        geoms: [{shape: capsule, radius: 0.012, length: 0.16, pos: [0.19, 0, 0.115], rpy_deg: [0, 90, 0], rgba: [0.15, 0.15, 0.15, 1]}]
      - name: rim
        frame: {pos: [0, 0, 0.14]}
  - name: whisk
    description: a balloon whisk
    xy: [-0.25, 0.12]
    yaw_deg: 30
    rgba: [0.85, 0.85, 0.88, 1]
    variation: {xy: 0.04, yaw_deg: 180}      # the whisk may point anywhere
    parts:
      - name: handle
        geoms: [{shape: capsule, radius: 0.012, length: 0.12, pos: [0.07, 0, 0.03], rpy_deg: [0, 90, 0], rgba: [0.2, 0.35, 0.6, 1]}]
      - name: head
        geoms: [{shape: capsule, radius: 0.03, length: 0.08, pos: [-0.07, 0, 0.03], rpy_deg: [0, 90, 0]}]
  - name: salt
    description: a salt shaker
    xy: [0.42, 0.2]
    rgba: [0.95, 0.95, 0.95, 1]
    parts:
      - name: body
        geoms: [{shape: cylinder, radius: 0.022, height: 0.09, pos: [0, 0, 0.045]}]
  - name: bowl
    description: a mixing bowl
    xy: [-0.38, -0.18]
    rgba: [0.9, 0.55, 0.35, 1]
    parts:
      - name: bottom
        geoms: [{shape: cylinder, radius: 0.06, height: 0.01, pos: [0, 0, 0.005]}]
      - name: wall
        geoms: [{shape: tube, radius: 0.09, thickness: 0.006, height: 0.08, pos: [0, 0, 0.05]}]

anchor_grasp:            # the handle, 3 cm out from its middle, from above; fingers across it
  object: pot
  part: handle
  point: [0.03, 0, 0]
  approach: [0, 0, -1]
  closing: [0, 1, 0]

summon:
  base: {xy: [-1.5, 0.9], yaw_deg: -31}
  look_at: table

ground_truth:
  mode: different_object
  target: {object: whisk, part: handle, point: [0.01, 0, 0]}
  motion_type: mixed_rotational
  linear: {toward: pot}
  angular: {vector: [0, 0, 1]}
  description: the blue handle of the whisk lying next to the pot


task_motion:             # clear the rim, bring the whisk's head over the pot, stir 3 circles of 3 cm
  name: stir
  carried: object
  segments:
    - {kind: translate, along: up, distance: 0.20}
    - {kind: transport, point: whisk/head, over: pot}
    - {kind: circle, about: angular, radius: 0.03, turns: 3, main: true}

variation:
  objects: {xy: 0.03, yaw_deg: 8}
  anchor_grasp: {point: 0.01, tilt_deg: 5, roll_deg: 10}
  summon: {xy: 0.1, yaw_deg: 5}
  table: {xy: 0.04, yaw_deg: 4}
  wheelchair: {xy: 0.04, yaw_deg: 4}
  furniture: {xy: 0.15, yaw_deg: 10}
