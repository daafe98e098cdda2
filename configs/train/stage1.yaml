# Stage 1 (SAM2Act) at paper scale: Hiera-B+ network, 224^2 renders, batch 24 per GPU on 8 GPUs (RVT-2 / SAM2Act),
# lr 1.25e-5 per sample (2.4e-3 at 192), 2000 warm-up steps then cosine; ~80k steps (RVT-2's released model_99).
#   torchrun --nproc_per_node=8 -m trainer.stage1 --config configs/train/stage1.yaml
model: configs/model/sam2act.yaml
model_overrides: []
batch_size: 192
data:
  demos: data/demos
  tasks: [ReopenDrawer-v1, PutBlockBack-v1, RearrangeBlock-v1]
  replay: data/replay
  episodes_per_task: 100
  starts_every: 10
optim:
  name: lamb
  lr_per_sample: 1.25e-5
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
  dir: runs/stage1_paper
  steps: 80000
  seed: 0
  log_every: 50
  image_every: 2000
  checkpoint_every: 5000
  device: auto
