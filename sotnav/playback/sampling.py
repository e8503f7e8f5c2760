"""Choose which recorded samples become animation frames, at most ``fps`` of them per second."""

from __future__ import annotations

import numpy as np

from sotnav.playback.errors import RecordingError

#: Highest accepted frame rate [1/s]; beyond it the page grows with no visible gain.
MAX_FPS: float = 60.0


def check_fps(fps: float) -> float:
    """Return ``fps`` as a float after checking 0 < fps <= MAX_FPS [1/s].

    Raises:
        RecordingError: If the frame rate is out of range or not a number.
    """
    value = float(fps)
    if not (np.isfinite(value) and 0.0 < value <= MAX_FPS):
        raise RecordingError(f"fps = {fps!r} must lie in (0, {MAX_FPS:g}] frames per second")
    return value


def select_frames(times_s: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the samples shown as animation frames.

    Samples denser than ``fps`` are decimated to the sample nearest each point of a regular
    grid at ``fps``; sparser samples are all kept (the viewer interpolates between them). The
    first and last samples are always kept.

    Args:
        times_s: (N,) strictly increasing sample times [s].
        fps: Frame rate [1/s], see :func:`check_fps`.

    Returns:
        (F,) strictly increasing int indices into ``times_s``, F <= N.
    """
    fps = check_fps(fps)
    n = times_s.size
    duration = float(times_s[-1] - times_s[0])
    n_grid = int(np.floor(duration * fps + 1e-9)) + 1
    if n <= n_grid:
        return np.arange(n)
    grid = times_s[0] + np.arange(n_grid) / fps
    right = np.clip(np.searchsorted(times_s, grid), 1, n - 1)
    left = right - 1
    nearest = np.where(grid - times_s[left] <= times_s[right] - grid, left, right)
    return np.unique(np.concatenate(([0], nearest, [n - 1])))


def frame_keys(times_s: np.ndarray, t0_s: float, fps: float) -> np.ndarray:
    """Animation key times in frame units (the unit meshcat clips use) of instants ``times_s``.

    Args:
        times_s: (F,) instants [s].
        t0_s: Instant shown at the start of the animation [s].
        fps: Frame rate of the clip [1/s].

    Returns:
        (F,) key times [frames].
    """
    return (np.asarray(times_s, dtype=float) - t0_s) * fps
