"""ManiSkill's trajectory replay on the episodes of this task pack.

    python -m tasks.replay traj_path=data/demos/ReopenDrawer-v1/episodes/seed_0000000.h5 use_env_states=true
    python -m tasks.replay traj_path=data/demos/ReopenDrawer-v1/episodes/seed_0000000.h5   # open loop, actions

ManiSkill's own ``python -m mani_skill.trajectory.replay_trajectory`` cannot open our episodes: the tasks exist
only after ``import tasks.envs``, which its script never does. This wrapper registers them, then runs its ``main``
with the settings above (each is the ManiSkill option of the same name; the others keep ManiSkill's defaults). The
episode's ``.json`` must sit beside its ``.h5`` (as ``tasks.generate`` writes them). It prints
``Replayed N episodes, S/N=...% demos saved``: an episode counts when the replay ends in the task's success state.
"""
from __future__ import annotations

import dataclasses
import json
import sys
from dataclasses import dataclass

from sam2act_ms.data.task_ids import COLOSSEUM_TASKS, MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import (InputError, at_least, check_input_file, command_name, input_errors, one_of,
                                  parse_command, setting)

PROG = "tasks.replay"


@dataclass
class ReplayConfig:
    traj_path: str = setting(help="the episode's .h5 trajectory (its .json beside it)")
    use_env_states: bool = setting(False, help="replay by the stored env states (the scene exactly as recorded) "
                                               "instead of the actions (open loop)")
    obs_mode: str | None = setting(None, help="observation mode to record with save_traj, e.g. rgb, rgbd, "
                                              "pointcloud (null: the trajectory's)")
    target_control_mode: str | None = setting(None, help="control mode to convert the actions to, e.g. "
                                                         "pd_ee_delta_pose (null: the trajectory's, pd_joint_pos)")
    sim_backend: str | None = setting(None, help="physx_cpu or physx_gpu (null: the one the trajectory was "
                                                 "recorded with)")
    save_traj: bool = setting(False, help="write the replayed trajectory beside the original (which is kept)")
    save_video: bool = setting(False, help="write a video of the replay beside the trajectory")
    render_mode: str = setting("rgb_array", help="what the video shows: rgb_array (the render camera), sensors "
                                                 "(the cameras) or all")
    max_retry: int = setting(0, help="replays to try again until the episode ends in the success state")
    allow_failure: bool = setting(False, help="keep replays that end unsolved in the saved trajectory and video")
    discard_timeout: bool = setting(False, help="drop replays cut off by the task's max_episode_steps")
    verbose: bool = setting(False, help="print ManiSkill's details of each replay")

    def check(self) -> None:
        one_of("render_mode", self.render_mode, ["rgb_array", "sensors", "all"])
        at_least("max_retry", self.max_retry, 0)
        check_trajectory_files(self.traj_path)


def check_trajectory_files(traj_path: str) -> str:
    """The env id the trajectory's json record names, after checking the .h5 and the .json beside it exist."""
    h5 = check_input_file(traj_path, "traj_path")
    if h5.suffix != ".h5":
        raise InputError(f"traj_path={traj_path!r} is not an .h5 trajectory")
    record = check_input_file(h5.with_suffix(".json"), "the trajectory's json record")
    try:
        return json.loads(record.read_text())["env_info"]["env_id"]
    except (ValueError, KeyError, TypeError) as e:
        raise InputError(f"{record} is not a ManiSkill trajectory record ({type(e).__name__}: {e})") from e


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, ReplayConfig, argv)
    from mani_skill.trajectory import replay_trajectory
    from mani_skill.utils.registration import REGISTERED_ENVS

    import tasks.envs  # noqa: F401  (registers the task pack: the point of this wrapper)

    with input_errors(command_name(PROG)):
        env_id = check_trajectory_files(config.traj_path)
        if env_id not in REGISTERED_ENVS:
            raise InputError(f"{config.traj_path} names env {env_id!r}, which is not registered; known envs "
                             f"include {sorted(MEMORYBENCH_TASKS + COLOSSEUM_TASKS)}")
    replay_trajectory.main(replay_trajectory.Args(**dataclasses.asdict(config)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
