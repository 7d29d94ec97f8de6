"""Videos of goop episodes: MP4 (H.264 through imageio-ffmpeg) or GIF, chosen by the suffix.

Videos play at the environment's real time rate, ``fps = 1 / dt`` (10 frames/s for dt = 0.1 s,
``env.metadata["render_fps"]``). Files are written atomically through
:func:`goop_env.files.atomic_output`: frames go to a temporary file in the same folder, renamed
to the target when complete; on any failure the temporary file is removed and nothing is left
behind.

- :class:`VideoWriter`: append frames one by one (MP4 streams to ffmpeg; GIF keeps them in
  memory, so keep GIFs short).
- :func:`write_video`: all frames of an iterable.
- :func:`record_frames` / :func:`render_record_video`: the frames of a saved
  :class:`~goop_env.rollout.RolloutRecord`, re-drawn from its states, violations and overlays
  without re-solving anything.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np

from goop_env.files import atomic_output, check_suffix

__all__ = [
    "VIDEO_SUFFIXES",
    "VideoWriter",
    "record_frames",
    "render_record_video",
    "write_video",
]

VIDEO_SUFFIXES = (".mp4", ".gif")


class VideoWriter:
    """Write frames ``(H, W, 3) uint8`` (all the same size) to ``path`` (``.mp4`` or ``.gif``) at
    ``fps`` frames per second; use as a context manager (the file appears on a clean exit only).

    MP4: H.264, yuv420p; odd frame sizes are padded by one edge pixel (the codec needs even ones).
    """

    def __init__(self, path: str | os.PathLike, fps: float):
        self.suffix = check_suffix(path, "video", VIDEO_SUFFIXES)
        if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
            raise ValueError(f"video fps must be a positive number, got {fps!r}")
        self.path, self.fps = Path(path), float(fps)
        self.frames = 0
        self._tmp: Path | None = None
        self._output: contextlib.ExitStack | None = None
        self._writer: Any = None
        self._gif_frames: list[np.ndarray] = []
        self._shape: tuple[int, ...] | None = None

    def __enter__(self) -> "VideoWriter":
        self._output = contextlib.ExitStack()
        self._tmp = self._output.enter_context(atomic_output(self.path))
        return self

    def append(self, frame: np.ndarray) -> None:
        if self._tmp is None:
            raise RuntimeError("VideoWriter.append outside its `with` block")
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"video frames must be (H, W, 3) uint8, got shape {frame.shape} dtype {frame.dtype}")
        if self._shape is None:
            self._shape = frame.shape
        elif frame.shape != self._shape:
            raise ValueError(f"video frame {self.frames} has shape {frame.shape}, earlier frames {self._shape}")
        if self.suffix == ".gif":
            self._gif_frames.append(frame.copy())
        else:
            if self._writer is None:
                import imageio.v2 as imageio

                self._writer = imageio.get_writer(
                    str(self._tmp), format="FFMPEG", mode="I", fps=self.fps, codec="libx264",
                    pixelformat="yuv420p", macro_block_size=1, quality=7, ffmpeg_log_level="error",
                )
            self._writer.append_data(_even(frame))
        self.frames += 1

    def __exit__(self, exc_type, exc, tb) -> bool:
        output, tmp = self._output, self._tmp
        self._output = self._tmp = None
        if exc_type is not None:  # the caller failed: drop the partial video, re-raise
            self._close_writer()
            return bool(output.__exit__(exc_type, exc, tb))
        with output:  # publishes the video on a clean exit, removes the temporary file otherwise
            try:
                if self.frames == 0:
                    raise ValueError(f"no frames to write to {str(self.path)!r}")
                self._finish(tmp)
            except BaseException:
                self._close_writer()
                raise
        return False

    def _finish(self, tmp: Path) -> None:
        if self.suffix == ".gif":
            import imageio.v3 as iio

            iio.imwrite(tmp, np.stack(self._gif_frames), extension=".gif",
                        duration=1000.0 / self.fps, loop=0)
            self._gif_frames = []
        else:
            writer, self._writer = self._writer, None
            writer.close()

    def _close_writer(self) -> None:
        self._gif_frames = []
        if self._writer is not None:
            writer, self._writer = self._writer, None
            with contextlib.suppress(Exception):
                writer.close()


def write_video(path: str | os.PathLike, frames: Iterable[np.ndarray], fps: float) -> int:
    """Write every frame of ``frames`` to ``path`` at ``fps``; returns the number of frames."""
    with VideoWriter(path, fps) as writer:
        for frame in frames:
            writer.append(frame)
    return writer.frames


def record_frames(record: Any, width: int = 960) -> Iterator[np.ndarray]:
    """The frames of a :class:`~goop_env.rollout.RolloutRecord`: ``record.steps + 1`` frames, frame
    ``k`` the state after step ``k`` with that step's violations and the overlays the policies
    had when choosing it -- the same frames a live rollout renders."""
    from goop_env.env import GoopEnv
    from goop_env.rendering import Renderer
    from goop_env.scenarios import scenario_from_dict

    env = GoopEnv(scenario_from_dict(record.scenario), render_mode="rgb_array")
    if list(env.possible_agents) != list(record.agents):
        raise ValueError(f"record agents {record.agents} do not match its scenario's players {env.possible_agents}")
    renderer = Renderer(env, width=width)
    states = record.states_array
    zeros = {a: [0.0] * len(record.preferences.get(a, [])) for a in record.agents}
    for k in range(len(states)):
        if k == 0:
            violations, overlays = zeros, {}
        else:
            violations = {a: record.violations[a][k - 1] for a in record.agents}
            overlays = record.overlays[k - 1] if k - 1 < len(record.overlays) else {}
        yield renderer.draw(states[k], t=k, violations=violations, overlays=overlays)


def render_record_video(record: Any, path: str | os.PathLike, progress: bool = False) -> int:
    """Render a video of ``record`` to ``path`` at ``1 / record.dt`` frames/s; returns the frame
    count."""
    check_suffix(path, "video", VIDEO_SUFFIXES)
    frames: Iterable[np.ndarray] = record_frames(record)
    if progress:
        from tqdm import tqdm

        frames = tqdm(frames, total=len(record.states), desc="replay", unit="frame")
    return write_video(path, frames, fps=1.0 / float(record.dt))


def _even(frame: np.ndarray) -> np.ndarray:
    h, w = frame.shape[:2]
    if h % 2 or w % 2:
        frame = np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
    return frame

