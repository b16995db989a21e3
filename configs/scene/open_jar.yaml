# A bimanual ADL of the paper's introduction: opening a jar (anchor holds the body, complement
# twists the lid about the jar's axis). Same object. Summoned from the west of the table.
# World frame as in box_lift.yaml: the user sits at the south edge facing north (+y).
name: open_jar
task: Help open the jar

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
  - name: jar
    description: a glass jar of jam
    xy: [0.04, 0.0]
    rgba: [0.6, 0.15, 0.3, 1]
    parts:
      - name: body
        geoms: [{shape: cylinder, radius: 0.045, height: 0.12, pos: [0, 0, 0.06]}]
      - name: lid
        geoms: [{shape: cylinder, radius: 0.047, height: 0.025, pos: [0, 0, 0.1325], rgba: [0.85, 0.75, 0.2, 1]}]
  - name: bread_board
    description: a board with bread
    xy: [-0.3, 0.12]
    rgba: [0.86, 0.74, 0.52, 1]
    parts:
      - name: board
        geoms: [{shape: box, size: [0.3, 0.2, 0.02], pos: [0, 0, 0.01]}]
  - name: knife
    description: a butter knife
    xy: [0.3, 0.15]
    yaw_deg: 70
    rgba: [0.8, 0.8, 0.82, 1]
    parts:
      - name: body
        geoms: [{shape: box, size: [0.2, 0.02, 0.008], pos: [0, 0, 0.004]}]

anchor_grasp:            # around the body, approaching from the anchor's side
  object: jar
  part: body
  axes: world
  approach: [-0.55, 0.84, 0]
  closing: [0.84, 0.55, 0]

summon:
  base: {xy: [-1.8, 0.2], yaw_deg: -8}
  look_at: table

ground_truth:
  mode: same_object
  target: {object: jar, part: lid}
  motion_type: rotational
  angular: {vector: [0, 0, 1], frame: jar}
  description: the golden lid of the jar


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
