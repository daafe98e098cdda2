# Stage 2 (SAM2Act+ memory fine-tune) at CPU scale, from the CPU-scale stage-1 run.
model: configs/model/sam2act_plus_cpu.yaml
model_overrides: []
init: runs/stage1/checkpoints/last.pt
windows: 1               # one window per step, as the paper runs one sequence per GPU
window: null             # memory.window_per_task: 13 for ReopenDrawer (its whole chain), 14 for the others
data:
  demos: data/demos
  tasks: [ReopenDrawer-v1, PutBlockBack-v1, RearrangeBlock-v1]
  replay: data/replay
  episodes_per_task: null
  starts_every: 10
optim:
  name: adamw              # measured at CPU scale (lr 1e-3); the paper configs use lamb
  lr_per_sample: 1.25e-4   # lr 1e-3 for a window of 8; the paper's 1.25e-6 per sample is for 12.5k steps at 320
  weight_decay: 1.0e-4
  betas: [0.9, 0.999]
  warmup_steps: 20
  min_lr_ratio: 0.01
  grad_clip: null
augment:
  # Off at CPU scale, measured on ReopenDrawer (validation memory decisions, 9 episodes): with one draw per window
  # 3/9 after 500 windows and 6/9 after 1,000; without augmentation 9/9 after 500.
  enabled: false
  per_window: true
  trans_range: 0.125
  yaw_range_deg: 45.0
run:
  dir: runs/stage2
  steps: 150
  seed: 0
  log_every: 10
  image_every: 50
  checkpoint_every: 50
  device: auto
