"""sam2act-ms task pack: ``import tasks`` registers every task with ManiSkill's ``gym.make`` registry and its
scripted demonstrator with :mod:`tasks.solvers.registry`.

``TASKS``: the MemoryBench tasks; ``COLOSSEUM_TASKS``: The Colosseum suite (:mod:`tasks.colosseum`).
"""
from tasks.colosseum import TASKS as COLOSSEUM_TASKS
from tasks.memorybench import MEMORYBENCH_TASKS
import tasks.solvers  # noqa: F401  (registers the demonstrators)

TASKS: tuple[str, ...] = MEMORYBENCH_TASKS

__all__ = ["COLOSSEUM_TASKS", "TASKS"]
