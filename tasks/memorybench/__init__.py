"""MemoryBench: three spatial-memory tasks (SAM2Act paper §5), registered with ManiSkill on import."""
from tasks.memorybench.base import CAMERA_NAMES, MemoryBenchEnv, balanced_variation
from tasks.memorybench.put_block_back import PutBlockBackEnv
from tasks.memorybench.rearrange_block import RearrangeBlockEnv
from tasks.memorybench.reopen_drawer import ReopenDrawerEnv

MEMORYBENCH_TASKS: tuple[str, ...] = ("ReopenDrawer-v1", "PutBlockBack-v1", "RearrangeBlock-v1")

__all__ = ["CAMERA_NAMES", "balanced_variation", "MEMORYBENCH_TASKS", "MemoryBenchEnv", "PutBlockBackEnv", "RearrangeBlockEnv",
           "ReopenDrawerEnv"]
