"""Rendering recorded episodes: trajectories with time marks (PNG) and animations (GIF).

Input is a rollout tensordict of one world, ``[T]`` (``env.rollout(...)`` of a batch-1 env,
squeezed) or ``[1, T]``: the root holds the state before each step and ``"next"`` the state after
it; the episode is cut at its first done step. Matplotlib's Agg backend and Pillow do the drawing;
no ffmpeg is needed. When the rollout carries ``("attention", "social")`` [T, N], humans are
coloured by their attention weight. Each step draws the humans present then (a recorded scene's people
come and go: its mask and the person each slot shows change), and the view frames the robot's path and
everyone who was there. For a unicycle robot (``heading=True``) a line from the robot's
centre to its rim shows its heading θ.
"""

from __future__ import annotations

from typing import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from matplotlib import animation  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from tensordict import TensorDictBase  # noqa: E402

from astg_rl.envs.dynamics import EVENT_NAMES  # noqa: E402
from astg_rl.envs.state import HUMAN, ROBOT  # noqa: E402
from astg_rl.io import atomic_write  # noqa: E402


class Episode:
    """One world's episode as NumPy arrays: robot [T+1, 9], humans [T+1, N, 5], static [N].

    ``time_step`` defaults to the rollout's own Δt (its "time" entries), so the time marks are right
    under any env config; ``heading``: draw the robot's heading (a unicycle robot's θ).
    """

    def __init__(self, rollout: TensorDictBase, time_step: float | None = None, heading: bool = False):
        self.heading = heading
        if rollout.batch_dims == 2:
            if rollout.batch_size[0] != 1:
                raise ValueError(f"render: expected one world, got a rollout of batch {list(rollout.batch_size)}")
            rollout = rollout[0]
        if rollout.batch_dims != 1:
            raise ValueError(f"render: expected a rollout [T] or [1, T], got {list(rollout.batch_size)}")
        done = rollout.get(("next", "done")).reshape(-1)
        last = int(done.nonzero()[0]) + 1 if done.any() else done.numel()
        rollout = rollout[:last]
        if time_step is None:
            if rollout.get("time", None) is None or rollout.get(("next", "time"), None) is None:
                raise ValueError("render: the rollout has no 'time' entries; pass time_step")
            time_step = float(rollout.get(("next", "time"))[0] - rollout.get("time")[0])
        self.time_step = time_step
        self.robot = torch.cat([rollout.get(("robot", "state")), rollout.get(("next", "robot", "state"))[-1:]]).numpy()
        self.humans = torch.cat([rollout.get(("humans", "state")), rollout.get(("next", "humans", "state"))[-1:]]).numpy()
        self.static = rollout.get(("humans", "static"))[0].numpy()
        self.masks = torch.cat([rollout.get(("humans", "mask")), rollout.get(("next", "humans", "mask"))[-1:]]).numpy()
        self.mask = self.masks.any(axis=0)  # [N]: slots that hold someone at some step
        person = rollout.get(("humans", "person"), None)  # a recorded scene: who each slot shows
        self.person = (np.zeros(self.masks.shape, dtype=np.int64) if person is None else
                       torch.cat([person, rollout.get(("next", "humans", "person"))[-1:]]).numpy())
        self.event = EVENT_NAMES[int(rollout.get(("next", "info", "event"))[-1])]
        attention = rollout.get(("attention", "social"), None)
        self.attention = None if attention is None else attention.reshape(last, -1).numpy()

    @property
    def steps(self) -> int:
        return self.robot.shape[0] - 1

    def heading_line(self, t: int) -> tuple[list[float], list[float]]:
        """x and y of the segment from the robot's centre to its rim along θ at step t."""
        row = self.robot[t]
        (px, py), r, theta = row[ROBOT.pos].tolist(), float(row[ROBOT.radius_index]), float(row[ROBOT.theta_index])
        return [px, px + r * np.cos(theta)], [py, py + r * np.sin(theta)]


ROBOT_COLOUR = "#d62728"  # red: in neither the attention map (viridis) nor HUMAN_COLOURS
HUMAN_COLOURS = [c for i, c in enumerate(plt.get_cmap("tab10").colors) if i != 3]  # tab10 without its red
STATIC_COLOUR = "0.45"
ATTENTION_MAP = "viridis"  # a human's attention weight over the step's most attended human's


def _human_colours(ep: Episode, t: int) -> list:
    cmap = plt.get_cmap(ATTENTION_MAP)
    colours = []
    for i in range(ep.humans.shape[1]):
        if ep.static[i]:
            colours.append(STATIC_COLOUR)
        elif ep.attention is not None:
            w = ep.attention[min(t, ep.attention.shape[0] - 1), i]
            colours.append(cmap(float(w) / max(float(ep.attention[min(t, ep.attention.shape[0] - 1)].max()), 1e-9)))
        else:
            colours.append(HUMAN_COLOURS[i % len(HUMAN_COLOURS)])
    return colours


def _mark_collision(ax, ep: Episode) -> None:
    """A collision episode: a black cross where the robot ended, labelled "collision"."""
    if ep.event == "collision":
        ax.plot(*ep.robot[-1, ROBOT.pos], "kX", markersize=12, markeredgecolor="white", zorder=5, label="collision")


def _legend(ax, ep: Episode) -> None:
    """What each colour and mark is: robot, goal, static humans, the collision."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=ROBOT_COLOUR, lw=2, label="robot"),
               Line2D([], [], color="black", marker="*", ls="", markersize=10, label="goal")]
    if ep.static[ep.mask].any():
        handles.append(Line2D([], [], color=STATIC_COLOUR, marker="o", ls="", fillstyle="none", label="static human"))
    if ep.event == "collision":
        handles.append(Line2D([], [], color="black", marker="X", ls="", markersize=9, label="collision"))
    ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.8)


def _attention_bar(fig, axes) -> None:
    """The colour bar of the humans' attention, for panels drawn with it."""
    from matplotlib.cm import ScalarMappable

    bar = fig.colorbar(ScalarMappable(cmap=ATTENTION_MAP), ax=axes, fraction=0.03, pad=0.02)
    bar.set_label("attention (of the most attended human's)")


def _setup_axes(ax, ep: Episode, title: str | None) -> None:
    points = np.concatenate([ep.robot[:, ROBOT.pos], ep.robot[:1, ROBOT.goal], ep.humans[ep.masks][:, HUMAN.pos]])
    low, high = points.min(axis=0), points.max(axis=0)
    centre = np.where(np.abs(low + high) < 1.0, 0.0, (low + high) / 2)  # a world around the origin stays centred there
    half = max(5.0, float(np.max(np.maximum(np.abs(high - centre), np.abs(low - centre)))) + 1.0)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.plot(*ep.robot[0, ROBOT.goal], "k*", markersize=14, label="goal")
    ax.set_title(f"{title + ': ' if title else ''}{ep.event}, {ep.steps * ep.time_step:.2f} s")


def _draw_trajectories(ax, ep: Episode, mark_every: float) -> None:
    every = max(1, int(round(mark_every / ep.time_step)))
    colours = _human_colours(ep, 0)
    for i in np.flatnonzero(ep.mask):  # one line per stretch of a slot showing one person
        run = ep.masks[:, i] & np.r_[True, ep.person[1:, i] == ep.person[:-1, i]]
        starts = np.flatnonzero(ep.masks[:, i] & ~np.r_[False, run[1:] & ep.masks[:-1, i]])
        for start in starts:
            end = start + 1
            while end < len(run) and ep.masks[end, i] and ep.person[end, i] == ep.person[start, i]:
                end += 1
            ax.plot(*ep.humans[start:end, i, HUMAN.pos].T, "-", color=colours[i], lw=1)
    ax.plot(*ep.robot[:, ROBOT.pos].T, "-", color=ROBOT_COLOUR, lw=2, label="robot")
    # a crowd of more than 8 people is drawn every few marks (15 humans: every 2nd, 20: every 3rd), the robot every mark
    people_every = every * -(-int((ep.mask & ~ep.static.astype(bool)).sum()) // 8)
    for t in range(0, ep.steps + 1, every):
        colours = _human_colours(ep, t)
        for i in np.flatnonzero(ep.masks[t]):
            if (ep.static[i] and t > 0) or (not ep.static[i] and t % max(people_every, 1) and t != ep.steps):
                continue
            ax.add_patch(Circle(ep.humans[t, i, HUMAN.pos], ep.humans[t, i, HUMAN.radius_index], fill=False, color=colours[i], lw=1))
        ax.add_patch(Circle(ep.robot[t, ROBOT.pos], ep.robot[t, ROBOT.radius_index], fill=True, color=ROBOT_COLOUR, alpha=0.5))
        if ep.heading:
            ax.plot(*ep.heading_line(t), "-", color="black", lw=1)
        ax.text(*ep.robot[t, ROBOT.pos], f"{t * ep.time_step:.0f}", fontsize=7, ha="center", va="center")


def render_png(rollouts: TensorDictBase | Mapping[str, TensorDictBase], path: str, time_step: float | None = None,
               mark_every: float = 1.0, heading: bool | Mapping[str, bool] = False) -> str:
    """Trajectories with time marks every ``mark_every`` seconds; one panel per rollout, side by side.
    ``heading``: draw the robot's heading, for every rollout or by rollout title."""
    if isinstance(rollouts, TensorDictBase):
        rollouts = {"": rollouts}
    headings = heading if isinstance(heading, Mapping) else {title: heading for title in rollouts}
    episodes = {title: Episode(r, time_step, bool(headings.get(title, False))) for title, r in rollouts.items()}
    fig = draw_episodes(episodes, mark_every)
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=100))
    plt.close(fig)
    return path


def draw_episodes(episodes: Mapping[str, Episode], mark_every: float = 1.0):
    """The figure of :func:`render_png`: one panel per episode, each with its legend (robot, goal, static
    humans, the collision marked where there is one), and the attention's colour bar when a panel has it."""
    fig, axes = plt.subplots(1, len(episodes), figsize=(5 * len(episodes) + 1, 5), squeeze=False,
                             layout="constrained")
    for ax, (title, ep) in zip(axes[0], episodes.items()):
        _setup_axes(ax, ep, title or None)
        _draw_trajectories(ax, ep, mark_every)
        _mark_collision(ax, ep)
        _legend(ax, ep)
    if any(ep.attention is not None for ep in episodes.values()):
        _attention_bar(fig, axes[0].tolist())
    return fig


def render_gif(rollout: TensorDictBase, path: str, time_step: float | None = None, fps: int = 8,
               title: str | None = None, heading: bool = False) -> str:
    """An animation of the episode, one frame per step, written as a GIF with Pillow (``heading``: with
    the robot's heading)."""
    ep = Episode(rollout, time_step, heading)
    fig, ax = plt.subplots(figsize=(5, 5))
    _setup_axes(ax, ep, title)
    n = ep.humans.shape[1]
    humans = [ax.add_patch(Circle((0, 0), ep.humans[0, i, HUMAN.radius_index], fill=True, alpha=0.7)) for i in range(n)]
    robot = ax.add_patch(Circle((0, 0), ep.robot[0, ROBOT.radius_index], color=ROBOT_COLOUR))
    (trail,) = ax.plot([], [], "-", color=ROBOT_COLOUR, lw=1.5)
    (pointer,) = ax.plot([], [], "-", color="black", lw=1.5)
    clock = ax.text(0.02, 0.96, "", transform=ax.transAxes, va="top")
    _legend(ax, ep)
    if ep.attention is not None:
        _attention_bar(fig, ax)

    def frame(t: int):
        colours = _human_colours(ep, t)
        for i, patch in enumerate(humans):
            patch.set_center(ep.humans[t, i, HUMAN.pos])
            patch.set_color(colours[i])
            patch.set_visible(bool(ep.masks[t, i]))
        robot.set_center(ep.robot[t, ROBOT.pos])
        trail.set_data(*ep.robot[: t + 1, ROBOT.pos].T)
        if ep.heading:
            pointer.set_data(*ep.heading_line(t))
        clock.set_text(f"t = {t * ep.time_step:.2f} s")
        if t == ep.steps:
            _mark_collision(ax, ep)  # on the last frame
        return [*humans, robot, trail, pointer, clock]

    anim = animation.FuncAnimation(fig, frame, frames=ep.steps + 1, blit=False)
    atomic_write(path, lambda p: anim.save(p, writer=animation.PillowWriter(fps=fps)))
    plt.close(fig)
    return path
