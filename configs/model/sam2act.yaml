# SAM2Act at paper scale (SAM2Act / RVT-2 settings; see sam2act_ms/models/config.py for every field).
# Table 6 ablations: upsampler.mode=single | upsampler.use_encoder_levels=false |
#                    encoder.enabled=false + upsampler.mode=single (RVT-2 baseline).
render:
  img_size: 224          # 3 virtual views of 224^2 (about 4.5 mm/px coarse, 1.1 mm/px fine)
  splat_radius: 2
  cameras: [front, left_shoulder, right_shoulder, wrist]
  scene_lo: [-0.45, -0.50, -0.02]
  scene_hi: [0.55, 0.50, 0.98]
  zoom_scale: 4.0
  fine_center_noise: 0.1
  heatmap_sigma: 1.5
  grid_size: null        # 224^3 candidates, like RVT-2
encoder:
  enabled: true
  size: base_plus        # SAM2.1 Hiera-B+
  input_size: 256        # the 224^2 RGB is resized to 256^2 -> levels 64^2, 32^2, 16^2
  checkpoint: null       # e.g. /path/to/sam2.1_hiera_base_plus.pt (then finetune auto = LoRA)
  finetune: auto
  lora_rank: 16
mvt:
  patch_size: 14         # 16 x 16 tokens per view
  patch_dim: 48
  sam_dim: 48
  proprio_dim: 32        # 48 + 48 + 32 = 128-d tokens
  attn_dim: 512
  heads: 8
  dim_head: 64
  depth_per_view: 4
  depth_joint: 4
  ff_mult: 4
  dropout: 0.1
upsampler:
  mode: multires
  use_encoder_levels: true
  mask_scale: 0.1
  hidden_mult: 2
heads:
  rotation_bins: 72
  teacher_shift: 2
language:
  clip_checkpoint: null  # a local open_clip RN50 file gives the paper's CLIP features; else MiniLM (bundled)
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
