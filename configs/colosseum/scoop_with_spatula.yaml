# Colosseum perturbations of ScoopWithSpatula-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: ScoopWithSpatula-v1
manipulated:              # MO: the spatula
  objects: [spatula]
  size: [0.75, 1.25]      # The Colosseum: spatula 0.75-1.25
receiving:                # RO: the cube it scoops
  objects: [cube]
  size: [0.75, 1.5]       # The Colosseum: cuboid 0.75-1.5
object_mass: [0.05, 0.3]  # kg (The Colosseum: spatula 0.1-1, in CoppeliaSim's units)
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 1             # The Colosseum: 1 + 1
  # [x_min, x_max, y_min, y_max]: beyond the cube (x <= 0.11), where the arm never goes.
  areas:
    - [0.24, 0.44, -0.40, -0.06]
    - [0.24, 0.44, 0.06, 0.36]
  half_size: [0.015, 0.035]
  min_gap: 0.03
