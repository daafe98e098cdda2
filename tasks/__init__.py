"""sam2act-ms task pack: ``import tasks`` registers every task with ManiSkill's ``gym.make`` registry and its
scripted demonstrator with :mod:`tasks.solvers.registry`.

``MEMORYBENCH_TASKS``: the MemoryBench tasks (:mod:`tasks.memorybench`); ``COLOSSEUM_TASKS``: The Colosseum suite
(:mod:`tasks.colosseum`). Both are defined in :mod:`sam2act_ms.data.task_ids`, which code that must not import
ManiSkill (the trainer) reads instead.
"""
from tasks.colosseum import COLOSSEUM_TASKS
from tasks.memorybench import MEMORYBENCH_TASKS
import tasks.solvers  # noqa: F401  (registers the demonstrators)

__all__ = ["COLOSSEUM_TASKS", "MEMORYBENCH_TASKS"]
