# Paper Table 1: "Help pour the bottle into the mug".
# The anchor holds the receiving mug by its body, from the side facing it; the complement is to
# grasp the bottle and pour: a tipping rotation about a horizontal axis toward the mug, with the
# bottle brought over it (mixed_rotational). Different objects.
# World frame as in box_lift.yaml: the user sits at the south edge facing north (+y).
name: pour
task: Help pour the bottle into the mug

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
  - name: mug
    description: a white ceramic mug
    xy: [0.05, 0.02]
    yaw_deg: 200
    rgba: [0.93, 0.93, 0.9, 1]
    parts:
      - name: bottom
        geoms: [{shape: cylinder, radius: 0.042, height: 0.006, pos: [0, 0, 0.003]}]
      - name: body
        geoms: [{shape: tube, radius: 0.042, thickness: 0.004, height: 0.094, pos: [0, 0, 0.053]}]
      - name: handle
        geoms:
          - {shape: box, size: [0.03, 0.012, 0.01], pos: [0.055, 0, 0.08]}
          - {shape: box, size: [0.03, 0.012, 0.01], pos: [0.055, 0, 0.025]}
          - {shape: box, size: [0.01, 0.012, 0.065], pos: [0.068, 0, 0.0525]}
  - name: bottle
    description: a one-litre plastic bottle filled with styrofoam balls
    xy: [-0.28, 0.12]
    rgba: [0.55, 0.8, 0.6, 1]
    parts:
      - name: body
        geoms: [{shape: cylinder, radius: 0.04, height: 0.2, pos: [0, 0, 0.1]}]
      - name: shoulder
        geoms: [{shape: cylinder, radius: 0.026, height: 0.03, pos: [0, 0, 0.215]}]
      - name: cap
        geoms: [{shape: cylinder, radius: 0.016, height: 0.025, pos: [0, 0, 0.2425], rgba: [0.1, 0.3, 0.8, 1]}]
  - name: plate
    description: a dinner plate
    xy: [0.35, 0.2]
    rgba: [0.95, 0.93, 0.88, 1]
    parts:
      - name: body
        geoms: [{shape: cylinder, radius: 0.12, height: 0.015, pos: [0, 0, 0.0075]}]
  - name: cutting_board
    description: a wooden cutting board
    xy: [-0.32, -0.22]
    rgba: [0.86, 0.74, 0.52, 1]
    parts:
      - name: board
        geoms: [{shape: box, size: [0.36, 0.24, 0.02], pos: [0, 0, 0.01]}]

anchor_grasp:            # around the upper body, from the anchor's side and a little above
  object: mug
  part: body
  point: [0, 0, 0.02]
  axes: world
  approach: [-0.55, 0.84, -0.25]
  closing: [0.84, 0.55, 0]

summon:
  base: {xy: [-1.5, 0.9], yaw_deg: -31}
  look_at: table

ground_truth:
  mode: different_object
  target: {object: bottle, part: body, point: [0, 0, 0.02]}
  motion_type: mixed_rotational
  linear: {toward: mug}
  angular: {tip_toward: mug}
  description: the body of the green bottle


task_motion:             # off the table by 5 cm, then tip 120 degrees toward the mug about the grasp centre
  name: pour
  carried: object
  segments:
    - {kind: translate, along: up, distance: 0.05}
    - {kind: rotate, about: angular, through: grasp, angle_deg: 120, main: true}

variation:
  objects: {xy: 0.03, yaw_deg: 8}
  anchor_grasp: {point: 0.01, tilt_deg: 5, roll_deg: 10}
  summon: {xy: 0.1, yaw_deg: 5}
  table: {xy: 0.04, yaw_deg: 4}
  wheelchair: {xy: 0.04, yaw_deg: 4}
  furniture: {xy: 0.15, yaw_deg: 10}
