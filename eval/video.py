"""Rollout videos: what the policy did in one closed-loop episode, as an H.264 MP4 (``python -m eval``'s
``video=true``, the default).

The frames show the front camera (or all cameras tiled) scaled up by a whole factor, with a text band below:

- at every executed keyframe step, the observation the policy acted on, held ``KEYFRAME_HOLD`` frames, with the
  step index, the predicted target (position, gripper, ignore-collision; the position is also marked in each
  camera's picture) and the task's latched subgoal flags (green once reached);
- while the arm carries a step out, one frame every ``VideoOptions.every`` control steps, under the same target;
- at the end, the final state, held ``KEYFRAME_HOLD`` frames, with success or failure.

``eval.rollout.Rollout.run`` feeds an :class:`EpisodeVideo`; ``<out>/<setting>/<task>/seed_<seed>.mp4`` is where
``python -m eval`` puts it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from sam2act_ms.utils.image import tile
from sam2act_ms.utils.video import Mp4Writer

VIDEO_FPS = 10
KEYFRAME_HOLD = 5  # frames (0.5 s) per observed keyframe step and for the final state
PANEL_PX = 384  # camera pictures are scaled up by a whole factor to at least this height
COLUMNS = 3  # cameras per row when all are tiled
FONT, FONT_SCALE, LINE_PX, MARGIN_PX = cv2.FONT_HERSHEY_SIMPLEX, 0.42, 15, 5
WHITE, GREY, GREEN, YELLOW = (255, 255, 255), (125, 125, 125), (90, 220, 90), (255, 210, 0)
NOT_SUBGOALS = ("success", "fail")  # flags of evaluate() that are outcomes, shown in the status line instead


@dataclass(frozen=True)
class VideoOptions:
    episodes: int  # the first N episodes of each task in a setting get a video
    every: int  # control steps between two frames while the arm moves (at 20 Hz control, 5: 4 frames a second)
    all_cameras: bool = False  # tile every camera instead of the front one


@dataclass(frozen=True)
class Prediction:
    """What the policy predicted at one keyframe step."""

    step: int  # 1-based policy step
    position: np.ndarray  # (3,) m, world frame
    gripper_open: bool
    ignore_collision: bool


def project(position: np.ndarray, intrinsic: np.ndarray, extrinsic: np.ndarray) -> tuple[float, float] | None:
    """World point (3,) -> pixel (u, v) of an OpenCV camera (``intrinsic_cv`` (3, 3), ``extrinsic_cv`` (3, 4)
    world to camera); None behind the camera."""
    camera = extrinsic @ np.append(position, 1.0)
    if camera[2] <= 1e-6:
        return None
    u, v, w = intrinsic @ camera
    return u / w, v / w


def wrap_words(words: list[str], width_px: int) -> list[str]:
    """Words -> lines of at most ``width_px`` pixels in the band's font (a longer word gets a line of its own)."""
    lines: list[str] = []
    for word in words:
        candidate = f"{lines[-1]}  {word}" if lines else word
        if lines and cv2.getTextSize(candidate, FONT, FONT_SCALE, 1)[0][0] <= width_px:
            lines[-1] = candidate
        else:
            lines.append(word)
    return lines or [""]


class EpisodeVideo:
    """One episode's video, written as it is played: ``with EpisodeVideo(path, options) as video:
    rollout.run(..., video=video)``; the MP4 appears, complete, when the block ends without an error.

    The rollout calls :meth:`begin` with the first observation, :meth:`keyframe` with each observation the policy
    acted on, :meth:`moving` with the pictures taken while the arm moves, and :meth:`end` with the last
    observation; each an observation tree as ``env.get_obs()`` (batched), of which the video reads its cameras'
    ``sensor_data/<camera>/rgb`` and ``sensor_param/<camera>``. ``frames`` = ``KEYFRAME_HOLD`` × (keyframe
    steps + 1) + ``moving_frames``."""

    def __init__(self, path: str | Path, options: VideoOptions):
        self.options = options
        self.writer = Mp4Writer(path, VIDEO_FPS)
        self.moving_frames = 0
        self.cameras: list[str] = []
        self._title, self._max_steps, self._scale = "", 0, 1
        self._subgoal_lines: list[str] = []
        self._prediction: Prediction | None = None  # the last one; set before any frame is drawn

    def __enter__(self) -> "EpisodeVideo":
        self.writer.__enter__()
        return self

    def __exit__(self, *exc) -> bool:
        return self.writer.__exit__(*exc)

    @property
    def frames(self) -> int:
        return self.writer.frames

    def begin(self, title: str, obs: dict, max_steps: int, flags: dict[str, bool]) -> None:
        """The cameras, the frame layout and the subgoal names."""
        self.cameras = list(obs["sensor_data"]) if self.options.all_cameras else ["front"]
        height, width = obs["sensor_data"]["front"]["rgb"].shape[1:3]
        self._scale = max(1, math.ceil(PANEL_PX / height))
        self._title, self._max_steps = title, max_steps
        band_width = width * self._scale * min(COLUMNS, len(self.cameras)) - 2 * MARGIN_PX
        self._subgoal_lines = wrap_words([k for k in flags if k not in NOT_SUBGOALS], band_width)

    def keyframe(self, obs: dict, prediction: Prediction, flags: dict[str, bool]) -> None:
        """The observation of a keyframe step and what the policy predicted from it."""
        self._prediction = prediction
        frame = self._frame(obs, f"step {prediction.step}/{self._max_steps}: observed, predicted", flags)
        for _ in range(KEYFRAME_HOLD):
            self.writer.write(frame)

    def moving(self, obs: dict, flags: dict[str, bool]) -> None:
        """A picture taken while the arm carries out the last prediction (``Rollout.pictures``)."""
        status = f"step {self._prediction.step}/{self._max_steps}: moving to the target"
        self.writer.write(self._frame(obs, status, flags))
        self.moving_frames += 1

    def end(self, obs: dict, flags: dict[str, bool], steps: int) -> None:
        outcome = "success" if flags.get("success") else "failure"
        frame = self._frame(obs, f"end after {steps} steps: {outcome}", flags)
        for _ in range(KEYFRAME_HOLD):
            self.writer.write(frame)

    def _frame(self, obs: dict, status: str, flags: dict[str, bool]) -> np.ndarray:
        """One video frame, (H, W, 3) uint8, H and W even."""
        panels = [self._panel(obs["sensor_data"][c]["rgb"][0, ..., :3].cpu().numpy(), obs["sensor_param"][c], c)
                  for c in self.cameras]
        picture = tile(panels, columns=min(COLUMNS, len(panels)), fill=0)
        frame = np.concatenate([picture, self._band(picture.shape[1], status, flags)], axis=0)
        return np.pad(frame, ((0, frame.shape[0] % 2), (0, frame.shape[1] % 2), (0, 0)))  # yuv420p: even sizes

    def _panel(self, image: np.ndarray, params: dict, camera: str) -> np.ndarray:
        """One camera's (H, W, 3) picture scaled up, the predicted position marked, named when there are several."""
        s = self._scale
        panel = cv2.resize(np.ascontiguousarray(image), None, fx=s, fy=s, interpolation=cv2.INTER_NEAREST)
        intrinsic, extrinsic = (params[k][0].cpu().double().numpy() for k in ("intrinsic_cv", "extrinsic_cv"))
        pixel = project(self._prediction.position, intrinsic, extrinsic)
        if pixel is not None:
            centre = (int(round((pixel[0] + 0.5) * s - 0.5)), int(round((pixel[1] + 0.5) * s - 0.5)))
            cv2.drawMarker(panel, centre, YELLOW, cv2.MARKER_TILTED_CROSS, 4 * s, 2, cv2.LINE_AA)
        if len(self.cameras) > 1:
            cv2.putText(panel, camera, (MARGIN_PX, LINE_PX), FONT, FONT_SCALE, WHITE, 1, cv2.LINE_AA)
        return panel

    def _band(self, width: int, status: str, flags: dict[str, bool]) -> np.ndarray:
        """The text under the picture: title, status, target, gripper and collision flags, subgoals."""
        p = self._prediction
        target = "target x {:+.3f} y {:+.3f} z {:+.3f} m".format(*p.position)
        action = (f"gripper {'open' if p.gripper_open else 'closed'}, "
                  f"{'ignore' if p.ignore_collision else 'avoid'} collisions")
        lines = [(self._title, WHITE), (status, WHITE), (target, YELLOW), (action, YELLOW)]
        band = np.zeros((MARGIN_PX + LINE_PX * (len(lines) + len(self._subgoal_lines)), width, 3), np.uint8)
        y = LINE_PX
        for text, colour in lines:
            cv2.putText(band, text, (MARGIN_PX, y), FONT, FONT_SCALE, colour, 1, cv2.LINE_AA)
            y += LINE_PX
        for line in self._subgoal_lines:
            x = MARGIN_PX
            for name in line.split("  "):
                colour = GREEN if flags.get(name) else GREY
                cv2.putText(band, name, (x, y), FONT, FONT_SCALE, colour, 1, cv2.LINE_AA)
                x += cv2.getTextSize(name + "  ", FONT, FONT_SCALE, 1)[0][0]
            y += LINE_PX
        return band
