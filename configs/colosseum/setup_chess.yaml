# Colosseum perturbations of SetupChess-v1 (fields: tasks/perturbations/config.py). Applicability follows the
# SAM2Act paper's appendix table for The Colosseum; friction and mass apply to free rigid manipulated objects.
task: SetupChess-v1
manipulated:              # MO: the chess pieces
  objects: [white_a_rook, white_b_knight, white_c_bishop, white_d_queen, white_e_king, white_f_bishop, white_g_knight,
            white_h_rook, black_a_rook, black_b_knight, black_c_bishop, black_d_queen, black_e_king, black_f_bishop,
            black_g_knight, black_h_rook]
  size: [0.75, 1.25]
receiving:                # RO: the chess board
  objects: [board]
object_mass: [0.01, 0.05]   # kg
object_friction: [0.75, 1.0]
light_color: [0.0, 0.5]
table_color: [0.25, 1.0]
camera_pose:
  cameras: [front, left_shoulder, right_shoulder]
  position: 0.10
  euler: 0.05
distractor:
  per_area: 2
  # [x_min, x_max, y_min, y_max]: either side of the board (|y| < 0.23 with its turn), where the arm never goes.
  areas:
    - [-0.10, 0.30, 0.27, 0.42]
    - [-0.10, 0.30, -0.42, -0.27]
  half_size: [0.015, 0.035]
  min_gap: 0.03
not_applicable:
  ro_texture: "The Colosseum leaves it out for this task (paper appendix table: -)"
  ro_size: "The Colosseum leaves it out for this task (paper appendix table: -)"
