# Colosseum perturbations of PutMoneyInSafe-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: PutMoneyInSafe-v1
manipulated:              # MO: the stack of money
  objects: [money]
  size: [0.5, 1.0]        # The Colosseum: money 0.5-1.0
receiving:                # RO: the safe (colour and texture only)
  objects: [safe]
object_mass: [0.05, 0.2]  # kg
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  # [x_min, x_max, y_min, y_max]: behind the safe (its back is at x <= 0.33), where the arm never goes.
  areas:
    - [0.36, 0.46, -0.40, -0.06]
    - [0.36, 0.46, 0.02, 0.36]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  ro_size: "The Colosseum leaves it out for this task (paper appendix table: -)"
