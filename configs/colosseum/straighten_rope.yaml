# Colosseum perturbations of StraightenRope-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: StraightenRope-v1
manipulated:              # MO: the rope (all its segments take one colour or texture, as The Colosseum's color_same)
  objects: [rope]
  same: true
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  # [x_min, x_max, y_min, y_max]: beyond the rope and its targets (x <= 0.13), where the arm never goes.
  areas:
    - [0.26, 0.44, -0.40, -0.06]
    - [0.26, 0.44, 0.02, 0.36]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  mo_size: "The Colosseum leaves it out for this task (paper appendix table: -)"
  ro_color: "The Colosseum leaves it out for this task (paper appendix table: -); its targets are invisible sensors"
  ro_texture: "The Colosseum leaves it out for this task (paper appendix table: -); its targets are invisible sensors"
  ro_size: "The Colosseum leaves it out for this task (paper appendix table: -); its targets are invisible sensors"
  object_friction: "the rope is an articulation (capsule links on joints), not a free rigid body"
  object_mass: "the rope is an articulation (capsule links on joints), not a free rigid body"
