# A bimanual ADL of the paper's introduction: lifting a tray with both hands at opposite ends.
# The anchor pinches the tray's right end rim from above; the complement is to lift the left
# end: straight up. Same object.
# World frame as in box_lift.yaml: the user sits at the south edge facing north (+y).
name: tray_lift
task: Help lift the tray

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
  - name: tray
    description: a serving tray with a low rim
    xy: [0.0, -0.1]
    rgba: [0.45, 0.3, 0.2, 1]
    parts:
      - name: base
        geoms: [{shape: box, size: [0.5, 0.34, 0.008], pos: [0, 0, 0.004]}]
      - name: front_rim
        geoms: [{shape: box, size: [0.476, 0.012, 0.04], pos: [0, -0.164, 0.028]}]
      - name: back_rim
        geoms: [{shape: box, size: [0.476, 0.012, 0.04], pos: [0, 0.164, 0.028]}]
      - name: left_end
        geoms: [{shape: box, size: [0.012, 0.34, 0.04], pos: [-0.244, 0, 0.028]}]
      - name: right_end
        geoms: [{shape: box, size: [0.012, 0.34, 0.04], pos: [0.244, 0, 0.028]}]
  - name: plate
    description: a dinner plate
    xy: [0.33, 0.24]
    rgba: [0.95, 0.93, 0.88, 1]
    parts:
      - name: body
        geoms: [{shape: cylinder, radius: 0.12, height: 0.015, pos: [0, 0, 0.0075]}]
  - name: cup
    description: a coffee cup
    xy: [-0.42, 0.22]
    rgba: [0.85, 0.3, 0.25, 1]
    parts:
      - name: bottom
        geoms: [{shape: cylinder, radius: 0.04, height: 0.006, pos: [0, 0, 0.003]}]
      - name: wall
        geoms: [{shape: tube, radius: 0.04, thickness: 0.004, height: 0.084, pos: [0, 0, 0.048]}]

anchor_grasp:            # the right end rim, 1 cm below its top, from above; fingers across it
  object: tray
  part: right_end
  point: [0, 0, 0.01]
  approach: [0, 0, -1]
  closing: [1, 0, 0]

summon:
  base: {xy: [-1.5, 0.9], yaw_deg: -31}
  look_at: table

ground_truth:
  mode: same_object
  target: {object: tray, part: left_end, point: [-0.006, 0, 0.005]}   # outer face of the left rim
  motion_type: linear
  linear: {vector: [0, 0, 1]}
  description: the left end of the tray, opposite the robot arm's grasp


task_motion:             # lift the tray 15 cm; the anchor co-lifts its end
  name: lift
  carried: object
  anchor_follows: true
  segments:
    - {kind: translate, along: up, distance: 0.15, main: true}

variation:
  objects: {xy: 0.03, yaw_deg: 6}
  anchor_grasp: {point: 0.01, tilt_deg: 5, roll_deg: 10}
  summon: {xy: 0.1, yaw_deg: 5}
  table: {xy: 0.04, yaw_deg: 4}
  wheelchair: {xy: 0.04, yaw_deg: 4}
  furniture: {xy: 0.15, yaw_deg: 10}
