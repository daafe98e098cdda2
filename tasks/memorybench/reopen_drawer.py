"""ReopenDrawer-v1: close the open drawer, press the button, then open that same drawer again.

After the drawer is closed all three drawers look alike, so which one to reopen can only come from memory.
Variations: which drawer (0 bottom, 1 middle, 2 top) starts open.
The drawers are soft-close: within ``CLOSED_BELOW`` of shut a spring (``SOFT_CLOSE_STIFFNESS``, preloaded past the
stop) pulls a drawer fully shut, as real runners do, so a drawer left ajar within the ``closed`` tolerance is shut
to the stop by the next observation and does not show which one it was (a policy does not push with the
demonstrators' overshoot). The spring force is a function of the drawer's opening alone: saved and restored states
play on exactly.
Success (ordered, latched at every physics step): ``closed`` (that drawer within 2 cm of shut), then
``button_pressed``, then ``reopened`` (that drawer open more than 15 cm); the other drawers must be shut at the end.
"""
from __future__ import annotations

import sapien
import torch

from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.articulation import Articulation

from tasks.memorybench.base import MemoryBenchEnv

# Cabinet geometry (metres), built in a cabinet frame whose -x axis is the drawers' opening direction and whose
# origin is on the table at the middle of the shut drawer fronts. The cabinet stands at the robot's left
# (+y), turned so its drawers open towards -y: the front and right-shoulder cameras see them side-on. It stands
# far enough out that a drawer opened 20 cm stays clear of the Panda's rest pose (at 0.20 an open middle drawer
# started inside the hand and was shut by the contact, not by the robot).
CABINET_X = 0.02
CABINET_FRONT_Y = 0.35
CABINET_YAW_Q = [0.7071068, 0.0, 0.0, 0.7071068]  # +90 deg about z: cabinet -x -> world -y
CABINET_DEPTH = 0.30
CABINET_WIDTH = 0.32
PLINTH_HEIGHT = 0.075
DRAWER_HEIGHT = 0.11
DRAWER_GAP = 0.012
WALL = 0.012
HANDLE_STANDOFF = 0.035  # handle bar centre in front of the drawer front
HANDLE_HALF = (0.009, 0.055, 0.009)
DRAWER_TRAVEL = 0.22
OPEN_Q = 0.20
CLOSED_BELOW = 0.02
REOPENED_ABOVE = 0.15
NUM_DRAWERS = 3
# Soft close: force -k (q + preload) on a drawer opened less than CLOSED_BELOW. At the stop it is 8 N, above the
# runners' friction (coefficient 0.3 on a 2.2 kg drawer: 6.6 N), so a drawer let go of anywhere under 2 cm is shut
# within 3 control steps (0.15 s; measured); pulling it open, the hand works against 8-16 N for the first 2 cm.
SOFT_CLOSE_STIFFNESS = 400.0  # N/m
SOFT_CLOSE_PRELOAD = 0.02  # m past the stop


def cabinet_pose() -> sapien.Pose:
    return sapien.Pose([CABINET_X, CABINET_FRONT_Y, 0.0], CABINET_YAW_Q)


def drawer_center_z(k: int, scale: float = 1.0) -> float:
    return (PLINTH_HEIGHT + DRAWER_GAP + k * (DRAWER_HEIGHT + DRAWER_GAP) + DRAWER_HEIGHT / 2) * scale


def build_cabinet(scene, name: str = "cabinet", scale: float = 1.0) -> Articulation:
    """A fixed cabinet of three prismatic drawers, each with a bar handle, built from boxes only.

    ``scale`` scales the geometry about the cabinet frame's origin (the middle of the drawer fronts, on the
    table); the drawers' travel stays the same."""
    body_mat = sapien.render.RenderMaterial(base_color=[0.55, 0.42, 0.30, 1.0], roughness=0.7)
    front_mat = sapien.render.RenderMaterial(base_color=[0.78, 0.66, 0.50, 1.0], roughness=0.6)
    handle_mat = sapien.render.RenderMaterial(base_color=[0.2, 0.2, 0.22, 1.0], roughness=0.3, metallic=0.6)

    def add_box(link, centre, half, material) -> None:
        pose = sapien.Pose([c * scale for c in centre])
        link.add_box_collision(pose, half_size=[h * scale for h in half])
        link.add_box_visual(pose, half_size=[h * scale for h in half], material=material)

    builder = scene.create_articulation_builder()
    body = builder.create_link_builder()
    body.set_name("cabinet_body")
    total_height = drawer_center_z(NUM_DRAWERS - 1) + DRAWER_HEIGHT / 2 + DRAWER_GAP + WALL
    cx = CABINET_DEPTH / 2
    panels = {
        # name: (centre, half size) in the cabinet frame (origin at the table, cabinet centre in x/y)
        "plinth": ([0, 0, PLINTH_HEIGHT / 2], [CABINET_DEPTH / 2, CABINET_WIDTH / 2, PLINTH_HEIGHT / 2]),
        "top": ([0, 0, total_height - WALL / 2], [CABINET_DEPTH / 2, CABINET_WIDTH / 2, WALL / 2]),
        "back": ([CABINET_DEPTH / 2 - WALL / 2, 0, total_height / 2], [WALL / 2, CABINET_WIDTH / 2, total_height / 2]),
        "left": ([0, CABINET_WIDTH / 2 - WALL / 2, total_height / 2], [CABINET_DEPTH / 2, WALL / 2, total_height / 2]),
        "right": ([0, -CABINET_WIDTH / 2 + WALL / 2, total_height / 2], [CABINET_DEPTH / 2, WALL / 2, total_height / 2]),
    }
    for centre, half in panels.values():
        add_box(body, [cx + centre[0], centre[1], centre[2]], half, body_mat)

    inner_half_y = CABINET_WIDTH / 2 - WALL - 0.004
    tray_depth = CABINET_DEPTH - WALL - 0.02
    for k in range(NUM_DRAWERS):
        drawer = builder.create_link_builder(body)
        drawer.set_name(f"drawer_{k}")
        z = drawer_center_z(k)
        # Link frame at the centre of the drawer front panel when shut.
        add_box(drawer, [WALL / 2, 0, 0], [WALL / 2, inner_half_y, DRAWER_HEIGHT / 2], front_mat)
        # Tray (visual and collision; it only touches the cabinet body, its parent, so no contact is simulated).
        for centre, half in (
            ([tray_depth / 2, 0, -DRAWER_HEIGHT / 2 + WALL / 2], [tray_depth / 2, inner_half_y, WALL / 2]),
            ([tray_depth / 2, inner_half_y - WALL / 2, 0], [tray_depth / 2, WALL / 2, DRAWER_HEIGHT / 2 - 0.01]),
            ([tray_depth / 2, -inner_half_y + WALL / 2, 0], [tray_depth / 2, WALL / 2, DRAWER_HEIGHT / 2 - 0.01]),
            ([tray_depth - WALL / 2, 0, 0], [WALL / 2, inner_half_y, DRAWER_HEIGHT / 2 - 0.01]),
        ):
            add_box(drawer, centre, half, front_mat)
        # Bar handle on two posts.
        add_box(drawer, [-HANDLE_STANDOFF, 0, 0], HANDLE_HALF, handle_mat)
        for side in (-1, 1):
            add_box(drawer, [-HANDLE_STANDOFF / 2, side * (HANDLE_HALF[1] - 0.008), 0],
                    [HANDLE_STANDOFF / 2, 0.006, 0.006], handle_mat)
        drawer.set_joint_name(f"drawer_{k}_joint")
        # The joint slides along its frame's x axis; yaw it by 180 degrees so positive q opens towards -x.
        yaw180 = [0.0, 0.0, 0.0, 1.0]
        drawer.set_joint_properties(
            type="prismatic",
            limits=[[0.0, DRAWER_TRAVEL]],
            pose_in_parent=sapien.Pose([0.0, 0.0, z * scale], yaw180),
            pose_in_child=sapien.Pose(q=yaw180),
            friction=0.0,
            damping=8.0,
        )
    builder.initial_pose = cabinet_pose()
    cabinet = builder.build(name=name, fix_root_link=True)
    for k in range(NUM_DRAWERS):
        # ManiSkill's builder ignores the friction field; a little friction keeps bumped drawers in place.
        cabinet.joints_map[f"drawer_{k}_joint"].set_friction(0.3)
    return cabinet


@register_env("ReopenDrawer-v1", max_episode_steps=900)
class ReopenDrawerEnv(MemoryBenchEnv):
    NUM_VARIATIONS = NUM_DRAWERS
    INSTRUCTION = "Close the opened drawer, push the button, and then open the previous drawer again"
    SUBGOALS = ("closed", "button_pressed", "reopened")
    ORDERED_SUBGOALS = True
    # In front of the shut handle (by the pull's length and an 8 cm pre-grasp), before it, at it, and pulled open.
    DECISION_OFFSETS = ((0.0, -(OPEN_Q + 0.08), 0.0), (0.0, -0.08, 0.0), (0.0, 0.0, 0.0), (0.0, -OPEN_Q, 0.0))

    def _load_task_objects(self, options: dict) -> None:
        self.cabinet = build_cabinet(self.scene, scale=self.object_scale("cabinet"))

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        qpos = torch.zeros(b, NUM_DRAWERS, device=self.device)
        qpos[torch.arange(b, device=self.device), self._variation[env_idx]] = OPEN_Q
        self.cabinet.set_qpos(qpos)
        self.cabinet.set_qvel(torch.zeros(b, NUM_DRAWERS, device=self.device))

    def _before_simulation_step(self) -> None:
        q = self.cabinet.get_qpos()
        pull = torch.where(q < CLOSED_BELOW, -SOFT_CLOSE_STIFFNESS * (q + SOFT_CLOSE_PRELOAD), torch.zeros_like(q))
        self.cabinet.set_qf(pull)

    def drawer_qpos(self) -> torch.Tensor:
        """(num_envs, 3) opening of each drawer in metres (0 = shut)."""
        return self.cabinet.get_qpos()

    def _target_drawer_q(self) -> torch.Tensor:
        return self.drawer_qpos().gather(1, self._variation[:, None])[:, 0]

    def _subgoal_conditions(self) -> dict[str, torch.Tensor]:
        q = self._target_drawer_q()
        return dict(closed=q < CLOSED_BELOW, button_pressed=self.button_pressed_now(), reopened=q > REOPENED_ABOVE)

    def _task_success(self, latched: dict[str, torch.Tensor]) -> torch.Tensor:
        q = self.drawer_qpos()
        others = torch.ones_like(q, dtype=torch.bool)
        others[torch.arange(self.num_envs, device=self.device), self._variation] = False
        others_shut = ((q < CLOSED_BELOW + 0.03) | ~others).all(dim=1)
        return super()._task_success(latched) & others_shut

    def handle_position(self, k: int, shut: bool = False) -> torch.Tensor:
        """(num_envs, 3) world position of the centre of drawer ``k``'s handle bar (as it is now, or when shut)."""
        if not 0 <= k < NUM_DRAWERS:
            raise ValueError(f"drawer index {k} out of range: allowed 0..{NUM_DRAWERS - 1}")
        q = self.drawer_qpos()[:, k] if not shut else torch.zeros(self.num_envs, device=self.device)
        scale = self.object_scale("cabinet")
        p = torch.zeros(self.num_envs, 3, device=self.device)
        p[:, 0] = CABINET_X
        p[:, 1] = CABINET_FRONT_Y - HANDLE_STANDOFF * scale - q
        p[:, 2] = drawer_center_z(k, scale)
        return p

    def variation_anchors(self) -> torch.Tensor:
        """(num_envs, 3, 3): each drawer's handle when shut (what is reopened after the cue)."""
        return torch.stack([self.handle_position(k, shut=True) for k in range(NUM_DRAWERS)], dim=1)
