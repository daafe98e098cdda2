# Colosseum perturbations of ReachAndDrag-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: ReachAndDrag-v1
manipulated:              # MO: the stick (the tool) and the cube it drags
  objects: [stick, cube]
  size: [0.8, 1.1]        # The Colosseum: stick 0.8-1.1, cube 0.5-1.0
receiving:                # RO: the three colour targets
  objects: [target_0, target_1, target_2]
  size: [0.75, 1.25]
object_mass: [0.05, 0.5]  # kg
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  # [x_min, x_max, y_min, y_max]: beyond the cube (x <= 0.17 with the stick behind it), where the arm never goes.
  areas:
    - [0.26, 0.44, -0.40, -0.06]
    - [0.26, 0.44, 0.02, 0.36]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  ro_color: "the targets' colours are the task's variation (the instruction names one)"
  ro_texture: "the targets' colours are the task's variation (the instruction names one)"
