"""MemoryBench: three spatial-memory tasks (SAM2Act paper §5), registered with ManiSkill on import."""
from sam2act_ms.data.task_ids import MEMORYBENCH_TASKS
from tasks.memorybench.base import CAMERA_NAMES, MemoryBenchEnv
from tasks.memorybench.put_block_back import PutBlockBackEnv
from tasks.memorybench.rearrange_block import RearrangeBlockEnv
from tasks.memorybench.reopen_drawer import ReopenDrawerEnv

__all__ = ["CAMERA_NAMES", "MEMORYBENCH_TASKS", "MemoryBenchEnv", "PutBlockBackEnv", "RearrangeBlockEnv",
           "ReopenDrawerEnv"]
