# Colosseum perturbations of InsertOntoSquarePeg-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: InsertOntoSquarePeg-v1
manipulated:              # MO: the square ring
  objects: [ring]
  size: [1.0, 1.25]
receiving:                # RO: the spokes' base plate (the spokes' colours are the variation, so they keep them)
  objects: [plate]
  size: [0.85, 1.15]
object_mass: [0.02, 0.2]   # kg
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
    - [0.25, 0.44, -0.40, -0.06]
    - [0.25, 0.44, 0.02, 0.36]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  mo_texture: "The Colosseum leaves it out for this task (paper appendix table: -)"
