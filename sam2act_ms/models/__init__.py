"""The SAM2Act policy network: SAM2 Hiera encoder (+ LoRA), coarse and fine MVT branches, multi-resolution upsampler,
rotation / gripper / collision heads, and the cached language features."""
from .config import (EncoderConfig, HeadsConfig, LanguageConfig, LossConfig, MVTConfig, ProprioConfig, RenderConfig,
                     SAM2ActConfig, UpsamplerConfig, load_model_config, model_config_from_dict)
from .heads import ActionHeads, ActionLogits
from .language import InstructionEmbeddings, build_text_encoder
from .mvt import BranchFeatures, MVTBranch
from .inputs import augment_scene, gripper_open_from_fingers, make_proprio, model_inputs
from .policy import CoarseOutput, SAM2ActPolicy, Scene, build_policy, heatmap_cross_entropy, parameter_counts
from .protocol import KeyframePolicy, KeyframePrediction
from .sam2_encoder import HIERA_PRESETS, LoRAQKV, SAM2Encoder, build_encoder, load_sam2_checkpoint

__all__ = [
    "SAM2ActConfig", "RenderConfig", "EncoderConfig", "MVTConfig", "UpsamplerConfig", "HeadsConfig", "LanguageConfig",
    "ProprioConfig", "LossConfig", "load_model_config", "model_config_from_dict",
    "SAM2ActPolicy", "build_policy", "CoarseOutput", "KeyframePolicy", "KeyframePrediction", "Scene", "BranchFeatures",
    "MVTBranch",
    "ActionHeads", "ActionLogits", "heatmap_cross_entropy", "make_proprio", "gripper_open_from_fingers", "parameter_counts",
    "model_inputs", "augment_scene",
    "SAM2Encoder", "LoRAQKV", "HIERA_PRESETS", "build_encoder", "load_sam2_checkpoint",
    "InstructionEmbeddings", "build_text_encoder",
]
