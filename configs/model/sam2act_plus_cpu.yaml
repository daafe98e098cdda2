# SAM2Act+ at CPU scale: sam2act_cpu.yaml (64-d tokens on an 8 x 8 grid, 64^2 heatmaps) plus a smaller memory.
# Fields as in sam2act_plus.yaml; keys given here are merged over the base file.
base: sam2act_cpu.yaml
memory:
  num_layers: 2
  mem_dim: 32
  num_maskmem: 13        # the paper's 9 does not hold our 12-14 keyframe chains: the cue would leave the bank
  num_heads: 1
  dim_feedforward: 256
  dropout: 0.1
  rope_theta: 10000.0
  mask_stride: 8         # the 64^2 heatmap reaches the 8^2 token grid with 3 stride-2 convs, no resize
  fuser_layers: 2
  fuser_kernel: 7
  window_per_task:      # the whole keyframe chain: every window starts at the episode start, as evaluation does
    ReopenDrawer-v1: 13   # its demos have 13 keyframes (12 before the canonical configurations)
    PutBlockBack-v1: 14
    RearrangeBlock-v1: 14
  default_window: 14
