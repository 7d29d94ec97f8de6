"""Videos of goop episodes: MP4 (H.264 through imageio-ffmpeg) or GIF, chosen by the suffix.

Videos play at the environment's real time rate, ``fps = 1 / dt`` (10 frames/s for dt = 0.1 s,
``env.metadata["render_fps"]``). Files are written atomically: frames go to a temporary file in
the same folder, renamed to the target when complete; on any failure the temporary file is
removed and nothing is left behind.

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
import tempfile
from pathlib import Path
from typing import Any, Iterable, Iterator

import numpy as np

__all__ = [
    "VIDEO_SUFFIXES",
    "VideoWriter",
    "atomic_output",
    "check_video_suffix",
    "publish",
    "record_frames",
    "render_record_video",
    "write_video",
]

VIDEO_SUFFIXES = (".mp4", ".gif")


def check_video_suffix(path: str | os.PathLike) -> str:
    """The lower-case suffix of ``path`` if it is a supported video format, else ``ValueError``."""
    suffix = Path(path).suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ValueError(
            f"unsupported video format {suffix or '(no suffix)'!r} in {str(path)!r}; expected one of {list(VIDEO_SUFFIXES)}"
        )
    return suffix


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path`` (same suffix); rename it to ``path`` when the block
    succeeds, remove it when the block raises. Creates missing parent folders."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        publish(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def publish(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Rename the finished temporary file ``tmp`` to ``path``, with the permissions a plain
    ``open(path, "w")`` would have given it (``mkstemp`` makes files private)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


class VideoWriter:
    """Write frames ``(H, W, 3) uint8`` (all the same size) to ``path`` (``.mp4`` or ``.gif``) at
    ``fps`` frames per second; use as a context manager (the file appears on a clean exit only).

    MP4: H.264, yuv420p; odd frame sizes are padded by one edge pixel (the codec needs even ones).
    """

    def __init__(self, path: str | os.PathLike, fps: float):
        self.suffix = check_video_suffix(path)
        if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
            raise ValueError(f"video fps must be a positive number, got {fps!r}")
        self.path, self.fps = Path(path), float(fps)
        self.frames = 0
        self._tmp: Path | None = None
        self._writer: Any = None
        self._gif_frames: list[np.ndarray] = []
        self._shape: tuple[int, ...] | None = None

    def __enter__(self) -> "VideoWriter":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=f".tmp{self.suffix}", dir=self.path.parent)
        os.close(fd)
        self._tmp = Path(tmp)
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
        tmp, self._tmp = self._tmp, None
        if exc_type is not None:  # the caller failed: drop the partial video, re-raise
            self._discard(tmp)
            return False
        try:
            if self.frames == 0:
                raise ValueError(f"no frames to write to {str(self.path)!r}")
            self._finish(tmp)
            publish(tmp, self.path)
        except BaseException:
            self._discard(tmp)
            raise
        return False

    def _discard(self, tmp: Path) -> None:
        self._close_writer()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)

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
    check_video_suffix(path)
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

