# An everyday bimanual task (issue 11): carrying a laundry basket by its two end handles.
# The anchor holds the basket's right handle; the complement is to grasp the left handle, lift the
# basket clear of the table and carry it 10 cm toward the user. Same object; a mixed program of
# two translations, the carry (horizontal) the main one.
# World frame as in box_lift.yaml: the user sits at the south edge facing north (+y).
name: laundry_basket
task: Help carry the laundry basket toward me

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
  - name: basket
    description: a plastic laundry basket with a handle at each end
    xy: [0.0, -0.08]
    rgba: [0.35, 0.6, 0.8, 1]
    parts:
      - name: bottom
        geoms: [{shape: box, size: [0.46, 0.32, 0.01], pos: [0, 0, 0.005]}]
      - name: front_wall
        geoms: [{shape: box, size: [0.44, 0.01, 0.20], pos: [0, -0.155, 0.11]}]
      - name: back_wall
        geoms: [{shape: box, size: [0.44, 0.01, 0.20], pos: [0, 0.155, 0.11]}]
      - name: left_wall
        geoms: [{shape: box, size: [0.01, 0.32, 0.20], pos: [-0.225, 0, 0.11]}]
      - name: right_wall
        geoms: [{shape: box, size: [0.01, 0.32, 0.20], pos: [0.225, 0, 0.11]}]
      - name: left_handle         # the bar first: the part frame is at its centre
        geoms:
          - {shape: capsule, radius: 0.012, length: 0.14, pos: [-0.275, 0, 0.19], rpy_deg: [90, 0, 0]}
          - {shape: box, size: [0.045, 0.012, 0.012], pos: [-0.2525, 0.07, 0.19]}
          - {shape: box, size: [0.045, 0.012, 0.012], pos: [-0.2525, -0.07, 0.19]}
      - name: right_handle
        geoms:
          - {shape: capsule, radius: 0.012, length: 0.14, pos: [0.275, 0, 0.19], rpy_deg: [90, 0, 0]}
          - {shape: box, size: [0.045, 0.012, 0.012], pos: [0.2525, 0.07, 0.19]}
          - {shape: box, size: [0.045, 0.012, 0.012], pos: [0.2525, -0.07, 0.19]}
  - name: detergent
    description: a bottle of laundry detergent
    xy: [-0.4, 0.25]
    rgba: [0.9, 0.5, 0.1, 1]
    parts:
      - name: body
        geoms: [{shape: box, size: [0.12, 0.08, 0.2], pos: [0, 0, 0.1]}]
  - name: towel
    description: a folded towel
    xy: [0.3, 0.26]
    rgba: [0.95, 0.95, 0.9, 1]
    parts:
      - name: body
        geoms: [{shape: box, size: [0.3, 0.2, 0.05], pos: [0, 0, 0.025]}]

anchor_grasp:            # the right handle's bar, from above; fingers across it
  object: basket
  part: right_handle
  approach: [0, 0, -1]
  closing: [1, 0, 0]

summon:
  base: {xy: [-1.5, 0.9], yaw_deg: -31}
  look_at: table

ground_truth:
  mode: same_object
  target: {object: basket, part: left_handle}    # the left bar's centre
  motion_type: linear
  linear: {vector: [-1, 0, 0], frame: wheelchair} # toward the user (W's -x)
  description: the left handle of the blue laundry basket, opposite the robot arm's grasp

task_motion:             # clear the table by 12 cm, then carry the basket 10 cm toward the user
  name: carry
  carried: object
  anchor_follows: true
  segments:
    - {kind: translate, along: up, distance: 0.12}
    - {kind: translate, along: linear, distance: 0.10, main: true}

variation:
  objects: {xy: 0.03, yaw_deg: 6}
  anchor_grasp: {point: 0.01, tilt_deg: 5, roll_deg: 10}
  summon: {xy: 0.1, yaw_deg: 5}
  table: {xy: 0.04, yaw_deg: 4}
  wheelchair: {xy: 0.04, yaw_deg: 4}
  furniture: {xy: 0.15, yaw_deg: 10}
