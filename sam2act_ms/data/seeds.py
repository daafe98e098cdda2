"""The seed ranges, one place for every command and script. Each range starts at its constant and runs up to the
next one; a demo range may not straddle ``TEST_SEED_START`` (``tasks.generate``), so no test seed is trained on.

- ``TRAIN_SEED_START`` (0): training demos (the demonstrators were tuned on the first hundred of them);
- ``MEMORYBENCH_CHECK_SEED_START`` (500,000): demonstrator checks of the MemoryBench tasks on seeds never tuned on
  (``tasks.perturbations.report``);
- ``COLOSSEUM_CHECK_SEED_START`` (600,000): demonstrator measurements of The Colosseum suite
  (``tasks.colosseum.measure``);
- ``VALIDATION_SEED_START`` (900,000): the held-out demos a training run scores itself on (``data.eval_demos``,
  ``run.eval_every``), so the test seeds stay unseen until the end;
- ``TEST_SEED_START`` (1,000,000): test episodes, closed-loop (``python -m eval``) and open-loop
  (``python -m eval.offline``).

A module of its own, free of heavy imports, so that command lines can show these defaults in ``--help`` before they
import ManiSkill or torch. The shell scripts read them from here too.
"""
TRAIN_SEED_START = 0
MEMORYBENCH_CHECK_SEED_START = 500_000
COLOSSEUM_CHECK_SEED_START = 600_000
VALIDATION_SEED_START = 900_000
TEST_SEED_START = 1_000_000
