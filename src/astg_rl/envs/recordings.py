"""Recorded pedestrians (ETH/UCY): reading the text files, and the tracks as positions at any time.

A recording is a text file of observations, one a line: ``frame  pedestrian_id  x  y`` (tab or
space separated, positions in metres), frames in increasing order. ``recording.seconds_per_frame``
converts frame numbers to seconds (ETH/UCY: 10 frames = 0.4 s, so 0.04). A pedestrian is present
from their first observation to their last; in between their position is interpolated linearly and
their velocity is that of the segment they are on (the interpolated path's own derivative).

Everything is checked when a file is read: a missing file, a line that is not four numbers, frames
going backwards, a NaN or infinite coordinate, or a pedestrian observed twice in one frame is a
:class:`RecordingError` naming the file and the line. Nothing downloads: the folder is
``env.recording.data`` or the ``ASTG_RL_ETH_UCY`` environment variable.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from astg_rl.config import ConfigError

DATA_VARIABLE = "ASTG_RL_ETH_UCY"  # the environment variable naming the folder of the recordings


class RecordingError(ConfigError):
    """A recording that cannot be read: the message names the file and the line."""


@dataclass(frozen=True)
class Track:
    """One pedestrian: observation times [K] (seconds, increasing) and positions [K, 2]."""

    times: np.ndarray
    xy: np.ndarray

    @property
    def first(self) -> float:
        return float(self.times[0])

    @property
    def last(self) -> float:
        return float(self.times[-1])


@dataclass(frozen=True, eq=False)  # one object per file (read_recording caches it): hashed by identity
class Recording:
    """The tracks of one file, with times in seconds from the file's first frame."""

    path: str
    tracks: tuple[Track, ...]
    duration: float  # seconds from the first observation to the last

    def present(self, t: float) -> np.ndarray:
        """Indices of the tracks present at time ``t`` (first <= t <= last), in track order."""
        return np.flatnonzero((self._firsts <= t) & (t <= self._lasts))

    @functools.cached_property
    def _firsts(self) -> np.ndarray:
        return np.array([track.first for track in self.tracks])

    @functools.cached_property
    def _lasts(self) -> np.ndarray:
        return np.array([track.last for track in self.tracks])

    def state_at(self, index: int, t: float) -> tuple[float, float, float, float]:
        """(x, y, vx, vy) of track ``index`` at time ``t`` within its span: linear interpolation of its
        observations, and the velocity of the segment ``t`` lies on (0 for a single observation)."""
        track = self.tracks[index]
        times, xy = track.times, track.xy
        if len(times) == 1:
            return float(xy[0, 0]), float(xy[0, 1]), 0.0, 0.0
        k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
        span = times[k + 1] - times[k]
        velocity = (xy[k + 1] - xy[k]) / span
        position = xy[k] + velocity * (t - times[k])
        return float(position[0]), float(position[1]), float(velocity[0]), float(velocity[1])

    def most_at_once(self, step: float) -> int:
        """The most tracks present at one time, over the times first + k·step of the recording."""
        times = np.arange(0.0, self.duration + 1e-9, step)
        counts = [(self._firsts <= t).sum() - (self._lasts < t).sum() for t in times]
        return int(max(counts, default=0))

    @functools.cached_property
    def positions(self) -> np.ndarray:
        """Every observed position [M, 2] (the walked area)."""
        return np.concatenate([track.xy for track in self.tracks])

    @functools.cached_property
    def velocities(self) -> np.ndarray:
        """Every segment's velocity [S, 2] (the flow of the scene)."""
        parts = [np.diff(track.xy, axis=0) / np.diff(track.times)[:, None] for track in self.tracks if len(track.times) > 1]
        return np.concatenate(parts) if parts else np.zeros((0, 2))


def speed_summary(recording: Recording) -> dict[str, float]:
    """How fast a recording's people walk, over every observed segment (m/s at the recording's frame
    period): mean, median, 90th percentile, and the share of segments above 1.5 m/s."""
    speeds = np.linalg.norm(recording.velocities, axis=-1)
    if not len(speeds):
        return {"mean": math.nan, "median": math.nan, "p90": math.nan, "above_1.5": math.nan}
    return {"mean": float(speeds.mean()), "median": float(np.median(speeds)),
            "p90": float(np.percentile(speeds, 90)), "above_1.5": float((speeds > 1.5).mean())}


def data_folder(configured: str | None) -> Path:
    """The folder of the recordings: ``env.recording.data``, else $ASTG_RL_ETH_UCY; ConfigError naming
    both when neither is set or the folder is not there."""
    folder = configured or os.environ.get(DATA_VARIABLE)
    if not folder:
        raise ConfigError(f"env.recording.data: not set; point it at a folder of ETH/UCY recordings or set "
                          f"{DATA_VARIABLE} to one")
    path = Path(folder).expanduser()
    if not path.is_dir():
        source = "env.recording.data" if configured else DATA_VARIABLE
        raise ConfigError(f"{source}: {str(path)!r} is not a folder")
    return path


@functools.lru_cache(maxsize=32)
def read_recording(path: str, seconds_per_frame: float) -> Recording:
    """The tracks of one recording file (cached per path and frame period; files are not expected to
    change during a run). RecordingError naming the file and line for anything malformed."""
    file = Path(path)
    if not file.is_file():
        raise RecordingError(f"recording {path!r}: no such file")
    rows: dict[int, list[tuple[float, float, float]]] = {}
    seen: set[tuple[float, int]] = set()
    previous = -math.inf
    with file.open() as handle:
        for number, line in enumerate(handle, start=1):
            fields = line.split()
            if not fields:
                continue
            where = f"recording {path!r}, line {number}"
            if len(fields) != 4:
                raise RecordingError(f"{where}: expected 4 numbers (frame, pedestrian, x, y), got {len(fields)} fields")
            try:
                frame, person, x, y = (float(v) for v in fields)
            except ValueError:
                raise RecordingError(f"{where}: not a number in {line.strip()!r}") from None
            if not all(math.isfinite(v) for v in (frame, person, x, y)):
                raise RecordingError(f"{where}: a coordinate is NaN or infinite in {line.strip()!r}")
            if frame < previous:
                raise RecordingError(f"{where}: frame {frame:g} comes after frame {previous:g} (frames go backwards)")
            if person != int(person):
                raise RecordingError(f"{where}: pedestrian id {person:g} is not an integer")
            if (frame, int(person)) in seen:
                raise RecordingError(f"{where}: pedestrian {int(person)} is observed twice in frame {frame:g}")
            seen.add((frame, int(person)))
            previous = frame
            rows.setdefault(int(person), []).append((frame, x, y))
    if not rows:
        raise RecordingError(f"recording {path!r}: no observations")
    start = min(obs[0][0] for obs in rows.values())
    end = max(obs[-1][0] for obs in rows.values())
    tracks = []
    for person in sorted(rows, key=lambda p: (rows[p][0][0], p)):  # by first appearance
        obs = np.array(rows[person], dtype=np.float64)
        tracks.append(Track((obs[:, 0] - start) * seconds_per_frame, obs[:, 1:3]))
    return Recording(str(file), tuple(tracks), (end - start) * seconds_per_frame)
