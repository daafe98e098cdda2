"""SetupChess-v1 (RLBench / The Colosseum ``setup_chess``): put the displaced chess pieces back on their starting
squares.

A chess board (8 x 8 squares of 4 cm, 1 cm thick) lies in front of the robot, rank 1 nearest it, the a-file at its
left. Sixteen pieces stand on it: White's back rank on rank 1 and Black's on rank 8 (rook, knight, bishop, queen,
king, bishop, knight, rook; cylinders 2.6 cm across, 4.5 to 7 cm tall, each with its own head), no pawns.
Randomizations: the board's position (centre x in [0.0, 0.04], y in [-0.03, 0.03]) and yaw (+-0.1 rad); which
pieces are displaced, and to which squares of ranks 3 to 6 (one per file, so no two stand side by side along a file).
Variations: how many pieces are displaced (one, two, three), as in RLBench.
Success (RLBench: every piece is detected on its starting square and nothing is grasped): every piece's centre is
within 1.2 cm of its starting square's centre, it stands upright (tilt under 0.3 rad) and no piece is grasped.
Deviations from RLBench: 16 pieces instead of 32 (no pawns: with them the Panda's open fingers, 8 cm apart, cannot
reach between the pieces of ranks 1 and 2); the pieces are primitives, not chess-set meshes; RLBench's board does
not turn.
"""
from __future__ import annotations

import numpy as np
import sapien
import torch

from mani_skill.utils.registration import register_env

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.colosseum.base import (ColosseumEnv, add_box, add_cylinder, build_dynamic, build_fixture, material, place,
                                  rotate_z)

SQUARE, BOARD_THICK, BORDER = 0.04, 0.01, 0.015
PIECE_RADIUS, BASE_HALF = 0.013, 0.004
BACK_RANK = ("rook", "knight", "bishop", "queen", "king", "bishop", "knight", "rook")  # files a..h
HEIGHTS = {"rook": 0.045, "knight": 0.05, "bishop": 0.055, "queen": 0.065, "king": 0.07}
SIDES = (("white", 0), ("black", 7))  # (colour, rank index)
BOARD_X, BOARD_Y, BOARD_YAW = (0.0, 0.04), (-0.03, 0.03), (-0.1, 0.1)
FREE_RANKS = (2, 3, 4, 5)  # rank indices 0..7: ranks 3 to 6
ON_SQUARE_XY, UPRIGHT_TILT = 0.012, 0.3


def square_local(file: int, rank: int) -> tuple[float, float]:
    """(x, y) of a square's centre in the board frame: rank 1 towards -x (the robot), the a-file towards +y."""
    return ((rank - 3.5) * SQUARE, (3.5 - file) * SQUARE)


def _board_parts(builder) -> None:
    light, dark, wood = material((0.9, 0.85, 0.7), 0.6), material((0.35, 0.22, 0.12), 0.6), material((0.45, 0.3, 0.18), 0.7)
    half = 4 * SQUARE + BORDER
    add_box(builder, (0, 0, BOARD_THICK / 2), (half, half, BOARD_THICK / 2), wood)
    for f in range(8):
        for r in range(8):
            x, y = square_local(f, r)
            add_box(builder, (x, y, BOARD_THICK - 0.0005), (SQUARE / 2, SQUARE / 2, 0.0005),
                    dark if (f + r) % 2 == 0 else light, collision=False)


def _piece_parts(builder, kind: str, rgb, s: float) -> None:
    """Origin at the centre of the piece's bottom face."""
    mat = material(rgb, 0.35)
    h = HEIGHTS[kind]
    add_cylinder(builder, (0, 0, h / 2), PIECE_RADIUS, h / 2, mat, s, collision=True, density=1500.0)
    add_cylinder(builder, (0, 0, BASE_HALF), PIECE_RADIUS + 0.003, BASE_HALF, mat, s, collision=False)
    if kind == "rook":
        add_cylinder(builder, (0, 0, h - 0.004), PIECE_RADIUS + 0.002, 0.004, mat, s, collision=False)
    elif kind == "knight":
        add_box(builder, (0.006, 0, h - 0.006), (0.012, 0.006, 0.008), mat, s, collision=False)
    elif kind == "king":
        add_box(builder, (0, 0, h + 0.008), (0.002, 0.002, 0.008), mat, s, collision=False)
        add_box(builder, (0, 0, h + 0.01), (0.006, 0.002, 0.002), mat, s, collision=False)
    else:  # bishop, queen: a ball on top
        builder.add_sphere_visual(sapien.Pose([0, 0, (h + 0.003) * s]), radius=0.006 * s, material=mat)


@register_env("SetupChess-v1", max_episode_steps=800)
class SetupChessEnv(ColosseumEnv):
    VARIATION_NAMES = ("one", "two", "three")
    INSTRUCTION = "place the {} remaining chess pieces in their initial positions on the board"

    def _load_task_objects(self, options: dict) -> None:
        self.board = build_fixture(self.scene, "board", _board_parts, (0.02, 0.0, 0.0))
        self.pieces, self.homes, self.kinds = [], [], []  # homes: (file, rank)
        for colour, rank in SIDES:
            rgb = (0.95, 0.93, 0.88) if colour == "white" else (0.12, 0.12, 0.13)
            for f, kind in enumerate(BACK_RANK):
                name = f"{colour}_{'abcdefgh'[f]}_{kind}"
                s = self.object_scale(name)
                x, y = square_local(f, rank)
                self.pieces.append(build_dynamic(self.scene, name, lambda b, k=kind, c=rgb, s=s: _piece_parts(b, k, c, s),
                                                 (0.02 + x, y, BOARD_THICK)))
                self.homes.append((f, rank))
                self.kinds.append(kind)
        self._displaced = torch.zeros(self.num_envs, len(self.pieces), dtype=torch.bool, device=self.device)

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        centre = self.uniform_position(env_idx, BOARD_X, BOARD_Y)
        yaw = self.uniform(env_idx, *BOARD_YAW)
        place(self.board, centre, yaw_quaternion(yaw))
        # Which pieces (the first 1..3 of a permutation), and to which files and free ranks.
        order = self.permutation(env_idx, len(self.pieces))
        files = self.permutation(env_idx, 8)
        ranks = torch.as_tensor(np.stack([rng.choice(FREE_RANKS, size=3) for rng in self._batched_episode_rng[env_idx]]),
                                dtype=torch.long, device=self.device)
        count = self._variation[env_idx] + 1
        squares = torch.stack([torch.tensor([square_local(0, r)[0] for r in range(8)]),
                               torch.tensor([square_local(f, 0)[1] for f in range(8)])])  # x by rank, y by file
        displaced = torch.zeros(b, len(self.pieces), dtype=torch.bool, device=self.device)
        local = torch.zeros(b, len(self.pieces), 2, device=self.device)
        for k, (f, r) in enumerate(self.homes):
            local[:, k, 0], local[:, k, 1] = squares[0, r], squares[1, f]
        for j in range(3):
            moved = j < count
            k = order[:, j]
            rows = torch.arange(b, device=self.device)[moved]
            displaced[rows, k[moved]] = True
            local[rows, k[moved], 0] = squares[0][ranks[moved, j]].to(self.device)
            local[rows, k[moved], 1] = squares[1][files[moved, j]].to(self.device)
        self._displaced[env_idx] = displaced
        for k, piece in enumerate(self.pieces):
            xyz = torch.zeros(b, 3, device=self.device)
            xyz[:, :2] = centre[:, :2] + rotate_z(local[:, k], yaw)
            xyz[:, 2] = BOARD_THICK
            place(piece, xyz, yaw_quaternion(yaw))

    def displaced_pieces(self) -> list[int]:
        """Indices into ``pieces`` of the first env's displaced pieces (the demonstrator's to-do list)."""
        return torch.nonzero(self._displaced[0]).flatten().tolist()

    def board_frame(self) -> tuple[torch.Tensor, torch.Tensor]:
        """((num_envs, 3) world centre, (num_envs,) yaw) of the board (one pose read: they are slow)."""
        pose = self.board.pose
        return pose.p, 2 * torch.atan2(pose.q[:, 3], pose.q[:, 0])

    def home_squares(self) -> torch.Tensor:
        """(num_envs, pieces, 3) world centres of the pieces' starting squares, on the board's top."""
        p, yaw = self.board_frame()
        local = torch.tensor([square_local(f, r) for f, r in self.homes], device=self.device)
        xy = torch.stack([rotate_z(local[k].expand(len(yaw), 2), yaw) for k in range(len(self.homes))], dim=1)
        z = torch.full((len(yaw), len(self.homes), 1), BOARD_THICK, device=self.device)
        return torch.cat([p[:, None, :2] + xy, z], dim=2)

    def evaluate(self) -> dict[str, torch.Tensor]:
        homes = self.home_squares()
        p = torch.stack([piece.pose.p for piece in self.pieces], dim=1)
        up = torch.stack([piece.pose.to_transformation_matrix()[:, 2, 2] for piece in self.pieces], dim=1)
        on = (torch.linalg.norm(p[..., :2] - homes[..., :2], dim=2) < ON_SQUARE_XY) \
            & (torch.acos(up.clamp(-1.0, 1.0)) < UPRIGHT_TILT)
        success = on.all(dim=1)
        if success.any():  # grasp checks are slow (contact queries): only when every piece is home
            success &= ~torch.stack([self.agent.is_grasping(piece) for piece in self.pieces], dim=1).any(dim=1)
        return dict(success=success, pieces_home=on.sum(dim=1), variation=self._variation.clone())

    def get_state_dict(self) -> dict:
        state = super().get_state_dict()
        state["task"]["displaced"] = self._displaced.clone()
        return state

    def set_state_dict(self, state: dict, env_idx: torch.Tensor | None = None) -> None:
        displaced = state.get("task", {}).get("displaced")
        super().set_state_dict(state, env_idx)
        if displaced is not None:
            self._displaced[slice(None) if env_idx is None else env_idx] = torch.as_tensor(displaced, device=self.device).bool()
