"""Colosseum perturbation factors for the task pack (The Colosseum, Pumacay et al., RSS 2024).

    env = gym.make("PutBlockBack-v1", perturbation="light_color")        # one factor
    env = gym.make("PutBlockBack-v1", perturbation=["mo_color", "distractor"])
    env = gym.make("PutBlockBack-v1", perturbation="all")                # every factor that applies
    applicable_factors("PutBlockBack-v1")                                # machine-readable applicability

Every factor is drawn again each episode from its own generator keyed by the episode seed (never from the
task's RNG), so ``reset(seed=s)`` rebuilds the same perturbed scene, and the unperturbed part of the scene for
a seed is the same under any factor. ``perturbation="none"`` (or no argument) changes nothing at all.
Per-task setup (manipulated/receiving objects, ranges, distractor areas): ``configs/colosseum/<task>.yaml``.
"""
from tasks.perturbations.config import TaskPerturbationConfig, applicable_factors, load_task_config
from tasks.perturbations.factors import (ALL, FACTORS, GEOMETRY_FACTORS, NONE, PHYSICAL_FACTORS, SETTINGS,
                                         VISUAL_FACTORS, FactorNotApplicable, parse_factor_names)
from tasks.perturbations.sampling import COLOR_LIBRARY, EpisodePerturbation, draw_episode
from tasks.perturbations.textures import NUM_TEXTURES, make_texture, texture_path

__all__ = [
    "ALL", "COLOR_LIBRARY", "FACTORS", "GEOMETRY_FACTORS", "NONE", "NUM_TEXTURES", "PHYSICAL_FACTORS", "SETTINGS",
    "VISUAL_FACTORS", "EpisodePerturbation", "FactorNotApplicable", "TaskPerturbationConfig", "applicable_factors",
    "draw_episode", "load_task_config", "make_texture", "parse_factor_names", "texture_path",
]
