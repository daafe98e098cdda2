"""The Colosseum (Pumacay et al., RSS 2024) task suite on ManiSkill3, one task per module; ``import tasks.envs``
registers them with ManiSkill.

``COLOSSEUM_TASKS`` lists the suite's env ids in the order of the SAM2Act paper's table "Full Results of SAM2Act for
Various Perturbations on The Colosseum" (defined in :mod:`sam2act_ms.data.task_ids`).
"""
from sam2act_ms.data.task_ids import COLOSSEUM_TASKS

__all__ = ["COLOSSEUM_TASKS"]
