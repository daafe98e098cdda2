"""H.264 MP4 files: an atomic streaming writer and what a written file holds.

The encoder is the ffmpeg that imageio-ffmpeg bundles (libx264, yuv420p: the MP4 that browsers, players and
LeRobot's decoders open); OpenCV's wheels carry no H.264 encoder. The rollout videos (``eval.video``) and the
LeRobot export (``tasks.export_lerobot``) write through :class:`Mp4Writer`.
"""
from __future__ import annotations

import contextlib
from pathlib import Path

import imageio_ffmpeg
import numpy as np

from sam2act_ms.utils.io import atomic_path

CODEC = "h264"
PIX_FMT = "yuv420p"


class Mp4Writer:
    """``with Mp4Writer(path, fps) as video: video.write(frame)``: (H, W, 3) uint8 RGB frames of one size, H and W
    even (yuv420p halves the chroma), streamed to ffmpeg as they come. The file appears under ``path``, complete,
    when the block ends without an error (``sam2act_ms.utils.io.atomic_path``); ``gop``: frames between two
    keyframes of the stream (small: quick random access, as LeRobot's decoders seek per frame)."""

    def __init__(self, path: str | Path, fps: float, crf: int = 23, gop: int | None = None):
        self.path = Path(path)
        self.fps = fps
        self.params = ["-crf", str(crf), "-movflags", "+faststart", "-f", "mp4"]  # -f: the temp name has no .mp4
        if gop is not None:
            self.params += ["-g", str(gop)]
        self.frames = 0
        self.size: tuple[int, int] | None = None  # (width, height), from the first frame
        self._stack = contextlib.ExitStack()
        self._tmp: Path | None = None
        self._encoder = None

    def __enter__(self) -> "Mp4Writer":
        self._tmp = self._stack.enter_context(atomic_path(self.path))
        return self

    def write(self, frame: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 RGB frame."""
        if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"{self.path.name}: frames are (H, W, 3) uint8, got {frame.shape} {frame.dtype}")
        size = (frame.shape[1], frame.shape[0])
        if self._encoder is None:
            if size[0] % 2 or size[1] % 2:
                raise ValueError(f"{self.path.name}: H.264 in yuv420p needs an even width and height, got {size}")
            self.size = size
            self._encoder = imageio_ffmpeg.write_frames(
                str(self._tmp), size, fps=self.fps, codec="libx264", pix_fmt_out=PIX_FMT, quality=None,
                macro_block_size=1, ffmpeg_log_level="error", output_params=self.params)
            self._encoder.send(None)
        elif size != self.size:
            raise ValueError(f"{self.path.name}: frame {self.frames} is {size}, the first was {self.size}")
        self._encoder.send(np.ascontiguousarray(frame))
        self.frames += 1

    def __exit__(self, *exc) -> bool:
        try:
            if self._encoder is not None:
                self._encoder.close()
            if exc[0] is None and self.frames == 0:
                raise ValueError(f"{self.path}: no frames written")
        except BaseException:
            self._stack.__exit__(*exc)
            raise
        return bool(self._stack.__exit__(*exc))


def mp4_info(path: str | Path) -> dict:
    """What a video file holds: ``{"codec", "pix_fmt", "fps", "width", "height", "frames"}`` (frames decoded and
    counted)."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    reader.close()
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    width, height = meta["size"]
    return {"codec": meta["codec"], "pix_fmt": meta["pix_fmt"].split("(")[0], "fps": meta["fps"], "width": width,
            "height": height, "frames": frames}
