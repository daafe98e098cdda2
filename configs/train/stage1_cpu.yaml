# Stage 1 (SAM2Act) at CPU scale: the CPU-scale network on all three MemoryBench tasks, 2 cores.
model: configs/model/sam2act_cpu.yaml
model_overrides: []
batch_size: 8
data:
  demos: data/demos
  tasks: [ReopenDrawer-v1, PutBlockBack-v1, RearrangeBlock-v1]
  replay: data/replay
  episodes_per_task: null
  starts_every: 10
optim:
  name: adamw              # measured at CPU scale (lr 1e-3); the paper configs use lamb
  lr_per_sample: 1.25e-4   # lr 1e-3 at batch 8: the paper's 1.25e-5 per sample is tuned for ~80k steps at batch 192
  weight_decay: 1.0e-4
  betas: [0.9, 0.999]
  warmup_steps: 50
  min_lr_ratio: 0.01
  grad_clip: null
augment:
  enabled: true
  trans_range: 0.125
  yaw_range_deg: 45.0
run:
  dir: runs/stage1
  steps: 400
  seed: 0
  log_every: 10
  image_every: 100
  checkpoint_every: 100
  device: auto
