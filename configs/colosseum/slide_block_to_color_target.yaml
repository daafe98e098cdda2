# Colosseum perturbations of SlideBlockToColorTarget-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: SlideBlockToColorTarget-v1
manipulated:              # MO: the block that is pushed
  objects: [block]
  size: [0.75, 1.25]
receiving:                # RO: the four colour targets (their colours are the variation)
  objects: [target_0, target_1, target_2, target_3]
  size: [0.75, 1.25]
object_mass: [0.1, 1.0]   # kg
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
    - [0.31, 0.46, -0.40, -0.06]
    - [0.31, 0.46, 0.02, 0.36]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  mo_size: "The Colosseum leaves it out for this task (paper appendix table: -)"
  ro_color: "the targets' colours are the task's variation"
  ro_texture: "The Colosseum leaves it out for this task (paper appendix table: -)"
  ro_size: "The Colosseum leaves it out for this task (paper appendix table: -)"
