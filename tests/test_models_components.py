"""SAM2Act building blocks: SAM2 encoder + LoRA, checkpoint loading, upsamplers, config, language (the rotation bins:
test_rotation.py)."""
from __future__ import annotations

import pytest
import torch

from model_batches import cpu_config
from sam2act_ms.models import HIERA_PRESETS, LoRAQKV, SAM2Encoder, build_encoder, load_sam2_checkpoint
from sam2act_ms.models.config import EncoderConfig, LanguageConfig
from sam2act_ms.models.upsampler import ConvexUpsample, MultiResUpsampler, SingleConvexUpsampler


# ------------------------------------------------------------------------------------------------ encoder
def test_encoder_levels_have_the_paper_strides():
    enc = SAM2Encoder("cpu", 128)
    levels = enc(torch.rand(2, 3, 64, 64))  # resized to 128 inside
    assert [tuple(level.shape) for level in levels] == [(2, 64, 32, 32), (2, 64, 16, 16), (2, 64, 8, 8)]


def test_lora_freezes_exactly_the_base_encoder_weights():
    torch.manual_seed(0)
    enc = build_encoder(EncoderConfig(size="cpu", input_size=128, finetune="lora", lora_rank=4))
    blocks = enc.image_encoder.trunk.blocks
    expected = sum(2 * 4 * (b.attn.qkv.base.in_features + b.attn.qkv.dim_out) for b in blocks)
    trainable = {n: p for n, p in enc.named_parameters() if p.requires_grad}
    assert sum(p.numel() for p in trainable.values()) == expected
    assert all(".lora_" in n for n in trainable)
    assert all(isinstance(b.attn.qkv, LoRAQKV) for b in blocks)

    base_before = {n: p.detach().clone() for n, p in enc.named_parameters() if not p.requires_grad}
    lora_before = {n: p.detach().clone() for n, p in trainable.items()}
    opt = torch.optim.AdamW(enc.parameters(), lr=1e-2, weight_decay=0.1)  # all params: frozen ones must not move
    loss = sum(level.square().mean() for level in enc(torch.rand(2, 3, 128, 128)))
    loss.backward()
    opt.step()
    for n, p in enc.named_parameters():
        if n in base_before:
            assert torch.equal(p, base_before[n]), n
    assert all(not torch.equal(trainable[n], lora_before[n]) for n in trainable if "lora_b" in n)


def test_lora_starts_at_the_base_model():
    torch.manual_seed(0)
    enc = SAM2Encoder("cpu", 128)
    x = torch.rand(1, 3, 128, 128)
    with torch.no_grad():
        before = enc(x)
        enc.add_lora(8)
        after = enc(x)
    assert all(torch.allclose(a, b, atol=1e-6) for a, b in zip(before, after))


def _official_style_checkpoint(encoder: SAM2Encoder, path, drop: str | None = None) -> None:
    model = {f"image_encoder.{k}": v for k, v in encoder.image_encoder.state_dict().items()}
    if drop is not None:
        model = {k: v for k, v in model.items() if drop not in k}
    # official checkpoints hold the whole SAM2 model: other modules must be ignored
    model["memory_attention.layers.0.linear1.weight"] = torch.zeros(4, 4)
    torch.save({"model": model}, path)


def test_checkpoint_round_trip(tmp_path):
    torch.manual_seed(1)
    source = SAM2Encoder("cpu", 128)
    path = tmp_path / "sam2_cpu.pt"
    _official_style_checkpoint(source, path)
    torch.manual_seed(2)
    loaded = build_encoder(EncoderConfig(size="cpu", input_size=128, checkpoint=str(path)))  # auto -> LoRA
    assert all(isinstance(b.attn.qkv, LoRAQKV) for b in loaded.image_encoder.trunk.blocks)
    x = torch.rand(1, 3, 128, 128)
    with torch.no_grad():
        assert all(torch.allclose(a, b, atol=1e-6) for a, b in zip(source(x), loaded(x)))


def test_checkpoint_loader_rejects_wrong_files(tmp_path):
    enc = SAM2Encoder("cpu", 128)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"definitely not a checkpoint")
    with pytest.raises(ValueError, match="not a PyTorch checkpoint"):
        load_sam2_checkpoint(enc, garbage)

    bare = tmp_path / "bare_state_dict.pt"
    torch.save(enc.state_dict(), bare)
    with pytest.raises(ValueError, match="expected a dict with a 'model' state dict"):
        load_sam2_checkpoint(enc, bare)

    incomplete = tmp_path / "incomplete.pt"
    _official_style_checkpoint(enc, incomplete, drop="blocks.1.")
    with pytest.raises(ValueError, match=r"missing keys \['trunk\.blocks\.1\."):
        load_sam2_checkpoint(enc, incomplete)

    other_size = tmp_path / "other_size.pt"
    torch.save({"model": {"image_encoder.trunk.patch_embed.proj.weight": torch.zeros(96, 3, 7, 7),
                          **{f"image_encoder.trunk.blocks.{i}.norm1.weight": torch.zeros(96) for i in range(12)}}},
               other_size)
    with pytest.raises(ValueError, match="looks like 'tiny'"):
        load_sam2_checkpoint(enc, other_size)

    with pytest.raises(FileNotFoundError):
        load_sam2_checkpoint(enc, tmp_path / "absent.pt")


def test_official_sizes_have_the_sam2_widths():
    assert HIERA_PRESETS["base_plus"].embed_dim == 112 and sum(HIERA_PRESETS["base_plus"].stages) == 24
    enc = SAM2Encoder("tiny", 256)
    assert enc.image_encoder.trunk.channel_list == [768, 384, 192, 96]


# ------------------------------------------------------------------------------------------------ upsampler
def test_convex_upsample_is_a_convex_combination_of_the_neighbourhood():
    torch.manual_seed(0)
    up = ConvexUpsample(4, 1, ratio=3)
    x = torch.randn(2, 4, 5, 5)
    out = up(x)
    assert out.shape == (2, 1, 15, 15)
    low = up.refine(x)
    # every output value lies within the min / max of the low-res values (zero padding included)
    padded = torch.nn.functional.pad(low, (1, 1, 1, 1))
    lo = -torch.nn.functional.max_pool2d(-padded, 3, stride=1)
    hi = torch.nn.functional.max_pool2d(padded, 3, stride=1)
    lo_up = lo.repeat_interleave(3, -1).repeat_interleave(3, -2)
    hi_up = hi.repeat_interleave(3, -1).repeat_interleave(3, -2)
    assert (out >= lo_up - 1e-5).all() and (out <= hi_up + 1e-5).all()


@pytest.mark.parametrize("img_size,grid", [(224, 16), (64, 8)])
def test_multires_upsampler_shapes_and_level_inputs(img_size, grid):
    torch.manual_seed(0)
    net = MultiResUpsampler(64, img_size, level_dim=32, mask_scale=0.1)
    tokens = torch.randn(2, 64, grid, grid)
    levels = (torch.randn(2, 32, 4 * grid, 4 * grid), torch.randn(2, 32, 2 * grid, 2 * grid))
    out = net(tokens, levels)
    assert out.shape == (2, 1, img_size, img_size)
    changed = net(tokens, (levels[0] * 2, levels[1]))
    assert not torch.allclose(out, changed)  # the L0 input reaches the heatmap
    no_levels = MultiResUpsampler(64, img_size, level_dim=None, mask_scale=0.1)
    assert no_levels(tokens).shape == (2, 1, img_size, img_size)
    assert SingleConvexUpsampler(64, img_size // grid, 0.1)(tokens).shape == (2, 1, img_size, img_size)


# ------------------------------------------------------------------------------------------------ config
def test_config_errors_name_the_bad_value():
    with pytest.raises(ValueError, match="encoder.input_size=96 must be 16 x the token grid"):
        cpu_config("encoder.input_size=96")
    with pytest.raises(ValueError, match="upsampler.mode='triple'"):
        cpu_config("upsampler.mode=triple")
    with pytest.raises(ValueError, match="no SAM2 levels"):
        cpu_config("encoder.enabled=false")
    with pytest.raises(ValueError, match="unknown config key"):
        cpu_config("mvt.depht=3")
    with pytest.raises(ValueError, match=r"render.scene_lo=\[-0.5, -0.5\]: expected a list of 3 values, got 2"):
        cpu_config("render.scene_lo=[-0.5,-0.5]")
    with pytest.raises(ValueError, match=r"encoder.enabled=1 \(int\): expected true or false"):
        cpu_config("encoder.enabled=1")


# ------------------------------------------------------------------------------------------------ language
def test_minilm_per_token_features_are_cached(tmp_path):
    from sam2act_ms.models import InstructionEmbeddings

    cfg = LanguageConfig(max_tokens=16, cache_dir=str(tmp_path))
    emb = InstructionEmbeddings(cfg)
    texts = ["close the opened drawer", "push the button", "close the opened drawer"]
    tokens, mask = emb(texts)
    assert tokens.shape == (3, 16, cfg.text_dim) and mask.dtype == torch.bool
    assert torch.equal(tokens[0], tokens[2]) and not torch.equal(tokens[0], tokens[1])
    n_real = int(mask[1].sum())
    assert 3 <= n_real < 16 and not mask[1, n_real:].any() and tokens[1, n_real:].abs().sum() == 0
    # a fresh cache reads the disk copy without loading the text encoder
    fresh = InstructionEmbeddings(cfg)
    again, _ = fresh(texts[:2])
    assert fresh._encoder is None and torch.equal(again, tokens[:2])


def test_clip_without_open_clip_errors_clearly(tmp_path):
    from sam2act_ms.models import build_text_encoder

    try:
        import open_clip  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="open_clip_torch"):
            build_text_encoder(LanguageConfig(clip_checkpoint=str(tmp_path / "RN50.pt")))
    else:
        with pytest.raises(FileNotFoundError, match="clip_checkpoint not found"):
            build_text_encoder(LanguageConfig(clip_checkpoint=str(tmp_path / "RN50.pt")))
