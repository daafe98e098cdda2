# Colosseum perturbations of ReopenDrawer-v1 (fields: tasks/perturbations/config.py).
task: ReopenDrawer-v1
manipulated:              # MO: the cabinet whose drawers are pushed and pulled (every link alike)
  objects: [cabinet]
  size: [0.85, 1.15]      # the drawers keep their 22 cm travel; below 0.85 a tray is shorter than it
receiving:                # RO: the button, acted on but never grasped
  objects: [button]
  size: [0.75, 1.25]
object_mass: [1.0, 4.0]   # kg per drawer; the default drawer is 2.24 kg
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  # Beside the cabinet (x <= 0.21 at the largest scale) and beyond the button, away from the drawers' fronts
  # where the arm works.
  areas:
    - [0.27, 0.44, -0.40, -0.08]
    - [0.27, 0.44, 0.02, 0.40]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable: {}
