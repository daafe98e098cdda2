# SAM2Act+ at paper scale: the SAM2Act model of sam2act.yaml plus the coarse-branch memory (SAM2 memory encoder,
# memory attention, per-view FIFO bank). Fields: sam2act_ms/models/memory.py (MemoryConfig); the base fields as in
# sam2act.yaml. Keys given here are merged over the base file.
base: sam2act.yaml
memory:
  num_layers: 4          # memory-attention layers at the 128-d MVT token width
  mem_dim: 64            # memory features (cross-attention kv_in_dim)
  num_maskmem: 9         # memories of the 9 previous keyframes per view (SAM2Act+ yaml; SAM2's code default is 7)
  num_heads: 1
  dim_feedforward: 2048
  dropout: 0.1
  rope_theta: 10000.0
  mask_stride: 16        # the 224^2 heatmap is resized to 256^2 and brought to 16^2 by 4 stride-2 convs
  fuser_layers: 2        # ConvNeXt blocks, 7x7 depthwise
  fuser_kernel: 7
  window_per_task:       # stage-2 window of consecutive keyframes (paper Appendix A)
    ReopenDrawer-v1: 8
    PutBlockBack-v1: 10
    RearrangeBlock-v1: 10
  default_window: 10
