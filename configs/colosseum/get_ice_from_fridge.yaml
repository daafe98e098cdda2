# Colosseum perturbations of GetIceFromFridge-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: GetIceFromFridge-v1
manipulated:              # MO: the cup
  objects: [cup]
  size: [0.75, 1.25]
receiving:                # RO: the fridge (body, dispenser and lever alike)
  objects: [fridge]
  size: [0.75, 1.0]
object_mass: [0.05, 0.3]   # kg
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  # [x_min, x_max, y_min, y_max]: beyond the task's objects (the fridge stands at y > 0.27), where the arm never goes.
  areas:
    - [0.26, 0.44, -0.40, -0.06]
    - [0.02, 0.20, -0.40, -0.16]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  ro_texture: "The Colosseum leaves it out for this task (paper appendix table: -)"
