# Colosseum perturbations of PutBlockBack-v1 (fields: tasks/perturbations/config.py).
task: PutBlockBack-v1
manipulated:              # MO: the block that is carried
  objects: [block]
  size: [0.75, 1.25]      # 3-5 cm cube; the gripper opens to 8 cm
receiving:                # RO: where the block is set down (the four colour patches and the centre)
  objects: [patch_0, patch_1, patch_2, patch_3, center]
  size: [0.75, 1.25]      # patches stay 2 cm or more apart
object_mass: [0.05, 0.5]  # kg; the default 4 cm block is 0.064 kg
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  # [x_min, x_max, y_min, y_max]: beyond the patches (x <= 0.21) and the button (x <= 0.16), where the arm
  # never goes.
  areas:
    - [0.25, 0.44, -0.40, -0.06]
    - [0.25, 0.44, 0.02, 0.36]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable: {}
