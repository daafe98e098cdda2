"""MemoryBench: three spatial-memory tasks (SAM2Act paper §5), one per module; ``import tasks.envs`` registers them
with ManiSkill."""
from sam2act_ms.data.task_ids import MEMORYBENCH_TASKS

__all__ = ["MEMORYBENCH_TASKS"]
