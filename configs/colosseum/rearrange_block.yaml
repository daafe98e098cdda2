# Colosseum perturbations of RearrangeBlock-v1 (fields: tasks/perturbations/config.py).
task: RearrangeBlock-v1
manipulated:              # MO: both blocks are carried
  objects: [patch_block, center_block]
  same: true              # the blocks must stay identical, or their looks would tell which one was moved
  size: [0.75, 1.25]
receiving:                # RO: the two patches
  objects: [patch_0, patch_1]
  size: [0.75, 1.25]
object_mass: [0.05, 0.5]
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  areas:                  # beyond the patches (x <= 0.08) and the button, where the arm never goes
    - [0.25, 0.44, -0.40, -0.06]
    - [0.25, 0.44, 0.02, 0.36]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable: {}
