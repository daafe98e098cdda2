# SAM2Act at CPU scale: the same architecture (SAM2 Hiera + FPN, coarse/fine MVT, multi-resolution upsampling),
# small enough to train on 2 CPU cores. Fields as in sam2act.yaml.
render:
  img_size: 64           # 3.1 cm/px coarse, 3.9 mm/px fine
  splat_radius: 1
  cameras: [front, left_shoulder, right_shoulder, wrist]
  scene_lo: [-0.45, -0.50, -0.02]
  scene_hi: [0.55, 0.50, 0.98]
  zoom_scale: 4.0
  fine_center_noise: 0.1
  heatmap_sigma: 1.5
  grid_size: null
encoder:
  enabled: true
  size: cpu              # custom Hiera: embed 16, stages (1, 1, 2, 1), FPN width 64
  input_size: 128        # levels 32^2, 16^2, 8^2
  checkpoint: null
  finetune: auto
  lora_rank: 16
mvt:
  patch_size: 8          # 8 x 8 tokens per view
  patch_dim: 24
  sam_dim: 24
  proprio_dim: 16        # 64-d tokens
  attn_dim: 64
  heads: 4
  dim_head: 16
  depth_per_view: 2
  depth_joint: 2
  ff_mult: 2
  dropout: 0.0          # attention dropout sends CPU attention to the slow math kernel (3x the MVT time)
upsampler:
  mode: multires
  use_encoder_levels: true
  mask_scale: 0.1
  hidden_mult: 1        # RVT-2 uses 2; 1 quarters the cost of the upsampler convs
heads:
  rotation_bins: 72
  teacher_shift: 2
language:
  clip_checkpoint: null
  max_tokens: 77
  cache_dir: null
proprio:
  episode_length: 25
  open_threshold: 0.035
loss:
  coarse_heatmap: 1.0
  fine_heatmap: 1.0
  rotation: 1.0
  gripper: 1.0
  collision: 1.0
