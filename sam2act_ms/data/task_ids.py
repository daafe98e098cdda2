"""The env ids of the task pack, defined here once and re-exported by it (``tasks.MEMORYBENCH_TASKS``,
``tasks.COLOSSEUM_TASKS``).

A module of its own, free of heavy imports: importing anything under ``tasks`` imports ManiSkill (it registers the
envs), and the trainer, which only reads existing demos, must know the task names without it. A test checks that
these are exactly the ids ``tasks.solvers.registry`` has a demonstrator for.
"""
MEMORYBENCH_TASKS: tuple[str, ...] = ("ReopenDrawer-v1", "PutBlockBack-v1", "RearrangeBlock-v1")
"""The MemoryBench spatial-memory tasks (SAM2Act paper §5), ``tasks.memorybench``."""

COLOSSEUM_TASKS: tuple[str, ...] = (
    "BasketballInHoop-v1",
    "CloseBox-v1",
    "CloseLaptopLid-v1",
    "EmptyDishwasher-v1",
    "GetIceFromFridge-v1",
    "Hockey-v1",
    "MeatOnGrill-v1",
    "MoveHanger-v1",
    "WipeDesk-v1",
    "OpenDrawer-v1",
    "SlideBlockToColorTarget-v1",
    "ReachAndDrag-v1",
    "PutMoneyInSafe-v1",
    "PlaceWineAtRackLocation-v1",
    "InsertOntoSquarePeg-v1",
    "StackCups-v1",
    "TurnOvenOn-v1",
    "StraightenRope-v1",
    "SetupChess-v1",
    "ScoopWithSpatula-v1",
)
"""The Colosseum suite, ``tasks.colosseum``, in the order of the SAM2Act paper's table "Full Results of SAM2Act for
Various Perturbations on The Colosseum"."""

REFERENCE_TASKS: tuple[str, ...] = ("PickCube-v1",)
"""ManiSkill's own tasks with a demonstrator here (``tasks.solvers.pick_cube``, which develops and tests the
pipeline)."""

DEMONSTRATOR_TASKS: tuple[str, ...] = tuple(sorted(MEMORYBENCH_TASKS + COLOSSEUM_TASKS + REFERENCE_TASKS))
"""Every task ``tasks.generate`` can make demos of, sorted."""
