"""ManiSkill's trajectory replay on the episodes of this task pack.

    python -m tasks.replay --traj-path data/demos/ReopenDrawer-v1/episodes/seed_0000000.h5 --use-env-states
    python -m tasks.replay --traj-path data/demos/ReopenDrawer-v1/episodes/seed_0000000.h5   # open loop, actions

ManiSkill's own ``python -m mani_skill.trajectory.replay_trajectory`` cannot open our episodes: the tasks exist
only after ``import tasks``, which its script never does. This wrapper registers them, then runs its ``main`` with
the same arguments (every option below is ManiSkill's). The episode's ``.json`` must sit beside its ``.h5`` (as
``tasks.generate`` writes them). It prints ``Replayed N episodes, S/N=...% demos saved``: an episode counts when
the replay ends in the task's success state.
"""
from __future__ import annotations

import json
import multiprocessing
import sys

import tasks  # registers the tasks with ManiSkill: the point of this wrapper
from sam2act_ms.utils.cli import InputError, check_input_file, input_errors

PROG = "python -m tasks.replay"


def check_trajectory(traj_path: str) -> None:
    """Input checks before ManiSkill opens the files: the .h5, its .json beside it, and a registered env id."""
    from mani_skill.utils.registration import REGISTERED_ENVS

    h5 = check_input_file(traj_path, "--traj-path")
    if h5.suffix != ".h5":
        raise InputError(f"--traj-path={traj_path!r} is not an .h5 trajectory")
    record = check_input_file(str(h5).replace(".h5", ".json"), "the trajectory's json record")
    try:
        env_id = json.loads(record.read_text())["env_info"]["env_id"]
    except (ValueError, KeyError, TypeError) as e:
        raise InputError(f"{record} is not a ManiSkill trajectory record ({type(e).__name__}: {e})") from e
    if env_id not in REGISTERED_ENVS:
        raise InputError(f"{record} names env {env_id!r}, which is not registered; known envs include "
                         f"{sorted(tasks.MEMORYBENCH_TASKS + tasks.COLOSSEUM_TASKS)}")


def main(argv: list[str] | None = None) -> int:
    import tyro
    from mani_skill.trajectory import replay_trajectory

    args = tyro.cli(replay_trajectory.Args, args=argv, prog=PROG, description=__doc__)
    with input_errors(PROG):
        check_trajectory(args.traj_path)
    if args.num_envs > 1:  # as ManiSkill's script does; a spawned worker imports this module, hence the tasks
        multiprocessing.set_start_method("spawn", force=True)
    replay_trajectory.main(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
