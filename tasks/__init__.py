"""sam2act-ms task pack. ``import tasks.envs`` registers every task with ManiSkill's ``gym.make`` registry and its
scripted demonstrator with :mod:`tasks.solvers.registry` (as ``import mani_skill.envs`` does ManiSkill's tasks).

``MEMORYBENCH_TASKS``: the MemoryBench tasks (:mod:`tasks.memorybench`); ``COLOSSEUM_TASKS``: The Colosseum suite
(:mod:`tasks.colosseum`). Both are defined in :mod:`sam2act_ms.data.task_ids`; ``import tasks`` imports nothing
else, so the pack's command lines answer ``--help`` and bad input before ManiSkill is imported.
"""
from sam2act_ms.data.task_ids import COLOSSEUM_TASKS, MEMORYBENCH_TASKS

__all__ = ["COLOSSEUM_TASKS", "MEMORYBENCH_TASKS"]
