# Colosseum perturbations of StackCups-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: StackCups-v1
manipulated:              # MO: the cups (whichever two are stacked depends on the variation)
  objects: [cup_0, cup_1, cup_2]
  same: true              # one size for all, so that they still nest
  size: [0.75, 1.25]
object_mass: [0.05, 0.3]  # kg
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  # [x_min, x_max, y_min, y_max]: beyond the cups (x <= 0.10), where the arm never goes.
  areas:
    - [0.26, 0.44, -0.40, -0.06]
    - [0.26, 0.44, 0.02, 0.36]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  mo_color: "the cups' colours are the task's variation (the instruction names one)"
  mo_texture: "the cups' colours are the task's variation (the instruction names one)"
