"""The state layout, named once: the columns of a robot row and of a human row.

| row | shape | columns |
|---|---|---|
| ("robot", "state") | [..., 9] | px, py, vx, vy, radius, gx, gy, v_pref, theta (world frame; θ the heading) |
| ("humans", "state"), a frame of ("humans", "history") | [..., N, 5] | px, py, vx, vy, radius (world frame) |

Code that reads or writes a row indexes it by these names, never by numbers::

    robot[..., ROBOT.goal]            # [..., 2]  gx, gy
    humans[..., HUMAN.radius]         # [..., N, 1]
    humans[..., HUMAN.radius_index]   # [..., N]  (an integer index drops the column dimension)

A name is a ``slice`` (or an ``int`` for ``*_index``), so indexing through it is the very tensor
operation (the same strided view) of the literal it replaces: results stay bit for bit what they were
(some kernels, atan2 among them, round differently on a differently laid-out input). The env's specs, the Gymnasium view and the memory check take
the widths from here too. The robot-centric features (SPEC §1.6) are named in
:mod:`astg_rl.models.features`.
"""

from __future__ import annotations

__all__ = ["HUMAN", "HUMAN_FIELDS", "ROBOT", "ROBOT_FIELDS", "columns", "row"]

ROBOT_FIELDS = ("px", "py", "vx", "vy", "radius", "gx", "gy", "v_pref", "theta")
HUMAN_FIELDS = ("px", "py", "vx", "vy", "radius")


def columns(fields: tuple[str, ...], first: str, last: str | None = None) -> slice:
    """The slice of ``fields`` from ``first`` to ``last`` (both included; ``last`` None: ``first`` alone)."""
    return slice(fields.index(first), fields.index(last or first) + 1)


def row(fields: tuple[str, ...], **values: float) -> list[float]:
    """One state row with every column named: ``row(ROBOT.fields, px=0.0, ...)``; a missing or
    unknown name is a KeyError naming it."""
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise KeyError(f"no column {unknown[0]!r} in a row of {', '.join(fields)}")
    return [values[name] for name in fields]


class ROBOT:
    """Columns of ("robot", "state") [..., 9]."""

    fields = ROBOT_FIELDS
    width = len(ROBOT_FIELDS)
    pos = columns(ROBOT_FIELDS, "px", "py")  # [..., 2]
    px, py = columns(ROBOT_FIELDS, "px"), columns(ROBOT_FIELDS, "py")  # [..., 1] each
    gx, gy = columns(ROBOT_FIELDS, "gx"), columns(ROBOT_FIELDS, "gy")  # [..., 1] each
    motion = columns(ROBOT_FIELDS, "px", "vy")  # [..., 4] px, py, vx, vy: what ORCA sees of a visible robot
    vel = columns(ROBOT_FIELDS, "vx", "vy")  # [..., 2]
    radius = columns(ROBOT_FIELDS, "radius")  # [..., 1]
    agent = columns(ROBOT_FIELDS, "px", "radius")  # [..., 5] px, py, vx, vy, radius: the robot as an agent
    goal = columns(ROBOT_FIELDS, "gx", "gy")  # [..., 2]
    v_pref = columns(ROBOT_FIELDS, "v_pref")  # [..., 1]
    theta = columns(ROBOT_FIELDS, "theta")  # [..., 1]
    kept = columns(ROBOT_FIELDS, "radius", "v_pref")  # [..., 4] radius, gx, gy, v_pref: what a step keeps
    radius_index = ROBOT_FIELDS.index("radius")
    v_pref_index = ROBOT_FIELDS.index("v_pref")
    theta_index = ROBOT_FIELDS.index("theta")


class HUMAN:
    """Columns of ("humans", "state") [..., N, 5] (and of each frame of ("humans", "history"))."""

    fields = HUMAN_FIELDS
    width = len(HUMAN_FIELDS)
    pos = columns(HUMAN_FIELDS, "px", "py")  # [..., 2]
    vel = columns(HUMAN_FIELDS, "vx", "vy")  # [..., 2]
    motion = columns(HUMAN_FIELDS, "px", "vy")  # [..., 4] px, py, vx, vy: what a step changes
    radius = columns(HUMAN_FIELDS, "radius")  # [..., 1]
    agent = columns(HUMAN_FIELDS, "px", "radius")  # [..., 5] px, py, vx, vy, radius: a human as an ORCA agent
    kept = slice(HUMAN_FIELDS.index("radius"), None)  # radius and any column after it: what a step keeps
    from_vel = slice(HUMAN_FIELDS.index("vx"), None)  # vx onwards: what constant-velocity motion keeps
    radius_index = HUMAN_FIELDS.index("radius")
