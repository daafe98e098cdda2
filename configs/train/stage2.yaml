# Stage 2 (SAM2Act+) at paper scale: one 10-keyframe window per GPU (bs 10 = num_maskmem + 1), lr 1.25e-6 per
# sample, 2000 warm-up steps then cosine, 20 epochs (~12.5k steps at 32 GPUs in the paper's README).
#   torchrun --nproc_per_node=8 -m trainer.stage2 --config configs/train/stage2.yaml
model: configs/model/sam2act_plus.yaml
model_overrides: []
init: runs/stage1_paper/checkpoints/last.pt
windows: 8
window: null
data:
  demos: data/demos
  tasks: [ReopenDrawer-v1, PutBlockBack-v1, RearrangeBlock-v1]
  replay: data/replay
  episodes_per_task: 100
  starts_every: 10
optim:
  name: lamb
  lr_per_sample: 1.25e-6
  weight_decay: 1.0e-4
  betas: [0.9, 0.999]
  warmup_steps: 2000
  min_lr_ratio: 0.01
  grad_clip: null
augment:
  enabled: true
  trans_range: 0.125
  yaw_range_deg: 45.0
run:
  dir: runs/stage2_paper
  steps: 12500
  seed: 0
  log_every: 50
  image_every: 1000
  checkpoint_every: 2500
  device: auto
