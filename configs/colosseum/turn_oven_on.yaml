# Colosseum perturbations of TurnOvenOn-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: TurnOvenOn-v1
manipulated:              # MO: the oven whose knob is turned (body and knob alike)
  objects: [oven]
  size: [0.75, 1.15]
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  # [x_min, x_max, y_min, y_max]: beyond the task's objects, where the arm never goes.
  areas:
    - [0.10, 0.40, -0.45, -0.30]
    - [0.10, 0.40, 0.30, 0.45]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  mo_texture: "The Colosseum leaves it out for this task (paper appendix table: -)"
  object_friction: "the manipulated object is articulated (a link on a joint), not a free rigid body"
  object_mass: "the manipulated object is articulated (a link on a joint), not a free rigid body"
