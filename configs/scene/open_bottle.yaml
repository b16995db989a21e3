# Paper Table 1: "Help open the water bottle".
# The anchor holds the bottle's body from the side; the complement is to unscrew the cap: a
# rotation about the bottle's axis (counter-clockwise seen from above: +z). Same object.
# World frame as in box_lift.yaml: the user sits at the south edge facing north (+y).
name: open_bottle
task: Help open the water bottle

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
  - name: bottle
    description: a half-litre water bottle
    xy: [0.04, 0.0]
    rgba: [0.7, 0.85, 0.95, 1]
    parts:
      - name: body
        geoms: [{shape: cylinder, radius: 0.033, height: 0.18, pos: [0, 0, 0.09]}]
      - name: shoulder
        geoms: [{shape: cylinder, radius: 0.022, height: 0.025, pos: [0, 0, 0.1925]}]
      - name: lid
        geoms: [{shape: cylinder, radius: 0.016, height: 0.022, pos: [0, 0, 0.216], rgba: [0.1, 0.3, 0.85, 1]}]
  - name: glass
    description: a water glass
    xy: [-0.3, 0.1]
    rgba: [0.7, 0.85, 0.95, 1]
    parts:
      - name: bottom
        geoms: [{shape: cylinder, radius: 0.035, height: 0.008, pos: [0, 0, 0.004]}]
      - name: wall
        geoms: [{shape: tube, radius: 0.035, thickness: 0.003, height: 0.112, pos: [0, 0, 0.064]}]
  - name: book
    description: a closed book
    xy: [0.35, 0.18]
    yaw_deg: 15
    rgba: [0.6, 0.15, 0.15, 1]
    parts:
      - name: body
        geoms: [{shape: box, size: [0.24, 0.17, 0.03], pos: [0, 0, 0.015]}]

anchor_grasp:            # around the body, 9 cm up, approaching from the anchor's side
  object: bottle
  part: body
  axes: world
  approach: [-0.55, 0.84, 0]
  closing: [0.84, 0.55, 0]

summon:
  base: {xy: [-1.5, 0.9], yaw_deg: -31}
  look_at: table

ground_truth:
  mode: same_object
  target: {object: bottle, part: lid}
  motion_type: rotational
  angular: {vector: [0, 0, 1], frame: bottle}
  description: the blue cap on top of the water bottle


task_motion:             # two full turns of the lid about its axis, regrasping when the wrist runs out
  name: unscrew
  carried: part
  regrasp: true
  segments:
    - {kind: rotate, about: angular, through: target_part, angle_deg: 720, main: true}

variation:
  objects: {xy: 0.03, yaw_deg: 8}
  anchor_grasp: {point: 0.01, tilt_deg: 5, roll_deg: 10}
  summon: {xy: 0.1, yaw_deg: 5}
  table: {xy: 0.04, yaw_deg: 4}
  wheelchair: {xy: 0.04, yaw_deg: 4}
  furniture: {xy: 0.15, yaw_deg: 10}
