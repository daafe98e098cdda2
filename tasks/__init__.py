"""sam2act-ms task pack: ``import tasks`` registers every task with ManiSkill's ``gym.make`` registry."""
from tasks.memorybench import MEMORYBENCH_TASKS

TASKS: tuple[str, ...] = MEMORYBENCH_TASKS

__all__ = ["TASKS"]
