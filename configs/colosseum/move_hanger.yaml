# Colosseum perturbations of MoveHanger-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: MoveHanger-v1
manipulated:              # MO: the clothes hanger
  objects: [hanger]
receiving:                # RO: the stand with the two poles
  objects: [stand]
object_mass: [0.05, 0.3]  # kg
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2             # The Colosseum: 4
  # [x_min, x_max, y_min, y_max]: behind the stand (its base reaches x <= 0.30), where the arm never goes.
  areas:
    - [0.32, 0.46, -0.40, -0.06]
    - [0.32, 0.46, 0.06, 0.40]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  mo_texture: "The Colosseum leaves it out for this task (paper appendix table: -)"
  ro_texture: "The Colosseum leaves it out for this task (paper appendix table: -)"
  mo_size: "The Colosseum leaves it out for this task (paper appendix table: -)"
  ro_size: "The Colosseum leaves it out for this task (paper appendix table: -)"
