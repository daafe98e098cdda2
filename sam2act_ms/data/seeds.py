"""The seed ranges: training demos use seeds from ``TRAIN_SEED_START``, test and evaluation episodes seeds from
``TEST_SEED_START``; a demo range may not straddle the boundary (``tasks.generate``), so the two never share a seed.

A module of its own, free of heavy imports, so that command lines can show these defaults in ``--help`` before they
import ManiSkill or torch. ``tasks.generate`` re-exports both.
"""
TRAIN_SEED_START = 0
TEST_SEED_START = 1_000_000
