# Colosseum perturbations of EmptyDishwasher-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: EmptyDishwasher-v1
manipulated:              # MO: the plate
  objects: [plate]
  size: [0.75, 1.15]
receiving:                # RO: the dishwasher (body, door and rack alike)
  objects: [dishwasher]
  size: [0.8, 1.0]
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
  # [x_min, x_max, y_min, y_max]: beside the dishwasher (x 0.1-0.45, |y| < 0.23), clear of its open door, of the
  # plate's drop point (x near 0, y near 0.3) and of the arm's way.
  areas:
    - [0.05, 0.40, -0.42, -0.27]
    - [0.26, 0.45, 0.27, 0.42]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  mo_texture: "The Colosseum leaves it out for this task (paper appendix table: -)"
