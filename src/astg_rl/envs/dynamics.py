"""Robot kinematics, separation, reward and the one-step lookahead (SPEC §1.4-1.5, §2).

One outcome function, :func:`step_outcome`, decides collision, goal, discomfort, timeout and the
reward. The simulator calls it with ORCA-moved humans; :func:`lookahead` calls it with
constant-velocity humans for K candidate robot velocities. All functions work over any leading
batch dims (``()``, ``[B]``, ``[B, K]``, ...). The functions of one step (kinematics, separation,
outcome, history) take torch tensors or NumPy arrays and return the same kind, bit for bit alike
(:mod:`astg_rl.envs.arrays`): the simulator steps on NumPy, the lookahead on torch.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase

from astg_rl.envs.arrays import Array, TorchOps, as_torch, lead_shape, on_torch, ops
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.frames import wrap_angle
from astg_rl.envs.rewards import ARRAY_REWARDS, REWARDS, StepEvents
from astg_rl.envs.state import HUMAN, ROBOT

# Event codes of ("info", "event").
EVENT_NONE = 0
EVENT_SUCCESS = 1
EVENT_COLLISION = 2
EVENT_TIMEOUT = 3
EVENT_NAMES = {EVENT_NONE: "none", EVENT_SUCCESS: "success", EVENT_COLLISION: "collision",
               EVENT_TIMEOUT: "timeout"}


def action_speeds(n_speeds: int, v_pref: float) -> torch.Tensor:
    """The discrete speeds [n_speeds] (float64), exponentially spaced: ``(e^{(k+1)/S} - 1) / (e - 1) * v_pref``."""
    k = torch.arange(n_speeds, dtype=torch.float64)
    return (torch.exp((k + 1) / n_speeds) - 1) / (math.e - 1) * v_pref


def action_velocities(n_speeds: int = 5, n_headings: int = 16, v_pref: float = 1.0) -> torch.Tensor:
    """The discrete holonomic action set [1 + n_speeds * n_headings, 2] (vx, vy), world frame.

    Index 0 is stop; index ``1 + h * n_speeds + k`` is speed k (exponentially spaced,
    ``(e^{(k+1)/S} - 1) / (e - 1) * v_pref``) along heading h of ``linspace(0, 2π, H)``.
    """
    speeds = action_speeds(n_speeds, v_pref)
    headings = torch.arange(n_headings, dtype=torch.float64) * (2 * math.pi / n_headings)
    vx = torch.cos(headings)[:, None] * speeds[None, :]
    vy = torch.sin(headings)[:, None] * speeds[None, :]
    moves = torch.stack([vx.reshape(-1), vy.reshape(-1)], dim=-1)
    return torch.cat([torch.zeros(1, 2, dtype=torch.float64), moves]).to(torch.float32)


def unicycle_actions(n_speeds: int = 5, n_rotations: int = 16, v_pref: float = 1.0,
                     rotation_constraint: float = math.pi / 3) -> torch.Tensor:
    """The discrete unicycle action set [1 + n_speeds * n_rotations, 2] (v, rotation), as CrowdNav's.

    Index 0 is stop (heading kept); index ``1 + h * n_speeds + k`` is speed k (spaced as in
    :func:`action_velocities`) after turning by rotation h of ``linspace(−c, c, R)``, c the rotation
    constraint (one rotation: 0, straight on; c = π: R turns evenly over the circle, −π included, π not).
    """
    speeds = action_speeds(n_speeds, v_pref)
    if n_rotations == 1:
        rotations = torch.zeros(1, dtype=torch.float64)
    elif rotation_constraint >= math.pi:  # −π and π are the same turn: spread R turns over the circle once
        rotations = torch.linspace(-math.pi, math.pi, n_rotations + 1, dtype=torch.float64)[:-1]
    else:
        rotations = torch.linspace(-rotation_constraint, rotation_constraint, n_rotations, dtype=torch.float64)
    moves = torch.stack([speeds[None, :].expand(n_rotations, -1).reshape(-1),
                         rotations[:, None].expand(-1, n_speeds).reshape(-1)], dim=-1)
    return torch.cat([torch.zeros(1, 2, dtype=torch.float64), moves]).to(torch.float32)


def action_table(cfg: EnvConfig) -> torch.Tensor:
    """The env's discrete actions [A, 2]: (vx, vy) for a holonomic robot, (v, rotation) for a unicycle."""
    if cfg.robot.kinematics == "unicycle":
        return unicycle_actions(cfg.n_speeds, cfg.n_headings, cfg.robot.v_pref, cfg.robot.rotation_constraint)
    return action_velocities(cfg.n_speeds, cfg.n_headings, cfg.robot.v_pref)


def executed_velocity(robot_state: Array, action: Array, kinematics: str = "holonomic") -> tuple[Array, Array]:
    """(velocity [..., 2], heading [..., 1]) the robot [..., 9] moves with under action rows [..., 2].

    Holonomic: the row is the velocity and the heading θ is kept. Unicycle: the row is (v, rotation);
    the robot turns first, θ' = θ + rotation (in [−π, π)), then moves at v along θ' (CrowdNav's order).
    """
    xp = ops(robot_state)
    lead = lead_shape(robot_state.shape[:-1], action.shape[:-1])
    theta = xp.expand(robot_state[..., ROBOT.theta], (*lead, 1))
    if kinematics == "holonomic":
        return xp.expand(action, (*lead, 2)), theta
    heading = on_torch(wrap_angle, theta + action[..., 1:2])
    return action[..., 0:1] * on_torch(lambda h: torch.cat([torch.cos(h), torch.sin(h)], dim=-1), heading), heading


def nearest_action(robot_state: torch.Tensor, velocity: torch.Tensor, table: torch.Tensor,
                   kinematics: str = "holonomic") -> torch.Tensor:
    """The index [...] of the action-table row [A, 2] whose executed velocity is nearest to ``velocity``
    [..., 2] for the robot [..., 9] (for a unicycle: the nearest feasible move from its heading)."""
    moves, _ = executed_velocity(robot_state.unsqueeze(-2), table, kinematics)  # [..., A, 2]
    return (velocity.unsqueeze(-2) - moves).norm(dim=-1).argmin(dim=-1)


def feasible_unicycle(robot_state: torch.Tensor, velocity: torch.Tensor, v_max: float,
                      rotation_constraint: float) -> torch.Tensor:
    """The continuous unicycle action (v, rotation) [..., 2] whose move is nearest to ``velocity`` [..., 2]:
    turn towards it by at most the constraint, then go at its projection on the new heading (0 to v_max);
    a wanted stop (0, 0) neither turns nor moves."""
    want = torch.atan2(velocity[..., 1:2], velocity[..., 0:1])
    rotation = wrap_angle(want - robot_state[..., ROBOT.theta]).clamp(-rotation_constraint, rotation_constraint)
    rotation = torch.where(velocity.norm(dim=-1, keepdim=True) > 0, rotation, torch.zeros_like(rotation))  # stop: no turn
    heading = robot_state[..., ROBOT.theta] + rotation
    along = velocity[..., 0:1] * torch.cos(heading) + velocity[..., 1:2] * torch.sin(heading)
    return torch.cat([along.clamp(0.0, v_max), rotation], dim=-1)


def preferred_velocity(position: Array, goal: Array, v_pref: Array | float) -> Array:
    """goal − position, scaled down to length v_pref when longer (SPEC §1.2). [..., 2]."""
    xp = ops(position)
    delta = goal - position
    dist = xp.norm(delta, keepdim=True)
    v_pref = xp.like(v_pref, delta)
    return delta * xp.where(dist > v_pref, v_pref / xp.clamp(dist, 1e-12), 1.0)


def clip_speed(velocity: Array, v_max: float) -> Array:
    """Scales velocities [..., 2] whose norm exceeds ``v_max`` down to ``v_max``."""
    xp = ops(velocity)
    speed = xp.norm(velocity, keepdim=True)
    return velocity * xp.where(speed > v_max, v_max / xp.clamp(speed, 1e-12), 1.0)


def closest_approach(rel_start: Array, rel_end: Array) -> Array:
    """Distance from the origin to the segment rel_start → rel_end. [..., 2] -> [...]."""
    xp = ops(rel_start)
    seg = rel_end - rel_start
    seg_sq = (seg * seg).sum(-1)
    t = -(rel_start * seg).sum(-1) / xp.clamp(seg_sq, 1e-12)
    t = xp.where(seg_sq > 0, xp.clamp(t, 0.0, 1.0), 0.0)
    return xp.norm(rel_start + t[..., None] * seg)


def step_outcome(
    cfg: EnvConfig,
    robot_pos: Array,
    robot_pos_next: Array,
    goal: Array,
    human_pos: Array,
    human_pos_next: Array,
    human_radius: Array,
    human_mask: Array,
    step_next: Array,
) -> dict[str, Array]:
    """The outcome of one step (SPEC §1.4), over any leading dims ``*L``.

    Shapes in: robot_pos, robot_pos_next, goal [*L, 2]; human_pos, human_pos_next [*L, N, 2];
    human_radius, human_mask [*L, N]; step_next [*L, 1] (step count after the step).
    Out: reward [*L, 1] float, event [*L] int64 (EVENT_*), d_min [*L, 1] (+inf without humans),
    discomfort [*L, 1] bool (the step is a discomfort step: no other event and d_min below the
    discomfort distance), terminated, truncated [*L, 1] bool.
    Order: timeout → collision → goal → discomfort → nothing. ``cfg`` is the env's config (the lookahead
    passes one with the reward it estimates); the reward is the registered reward ``cfg.reward.kind``
    (:data:`astg_rl.envs.rewards.REWARDS`) plus ``cfg.reward.progress`` × the distance to the goal gained.
    The reward function gets the arrays as they are when it is registered with ``arrays=True``, else
    torch views of them.
    """
    xp = ops(robot_pos)
    gap = closest_approach(human_pos - robot_pos[..., None, :], human_pos_next - robot_pos_next[..., None, :])
    gap = gap - human_radius - cfg.robot.radius
    gap = xp.where(human_mask, gap, math.inf)
    if gap.shape[-1] > 0:
        d_min = xp.amin(gap)
    else:
        d_min = xp.full((*gap.shape[:-1], 1), math.inf, gap)
    timeout, d_min = xp.broadcast(step_next >= cfg.max_steps, d_min)
    collision = ~timeout & (d_min < 0)
    reached = xp.norm(robot_pos_next - goal, keepdim=True) < cfg.robot.radius
    success = ~timeout & ~collision & reached
    discomfort = ~timeout & ~collision & ~success & (d_min < cfg.discomfort_dist)
    events = (gap, d_min, success, collision, timeout, discomfort)
    if xp is TorchOps or cfg.reward.kind in ARRAY_REWARDS:
        reward = REWARDS[cfg.reward.kind](cfg, StepEvents(*events))
    else:  # a reward of torch tensors, on views of the arrays
        reward = REWARDS[cfg.reward.kind](cfg, StepEvents(*map(as_torch, events))).numpy()
    if cfg.reward.progress:  # the distance to the goal gained in the step
        gained = xp.norm(robot_pos - goal, keepdim=True) - xp.norm(robot_pos_next - goal, keepdim=True)
        reward = reward + cfg.reward.progress * gained
    event = xp.where(success, EVENT_SUCCESS, EVENT_NONE)  # int64 on both
    event = xp.where(collision, EVENT_COLLISION, event)
    event = xp.where(timeout, EVENT_TIMEOUT, event)
    return {
        "reward": reward,
        "event": event[..., 0],
        "d_min": d_min,
        "discomfort": discomfort,
        "terminated": collision | success,
        "truncated": timeout,
    }


@functools.lru_cache(maxsize=None)
def pairs_once(n: int) -> np.ndarray:
    """[n, n] bool, True above the diagonal: each pair of n humans once (shared: not to be written)."""
    return np.triu(np.ones((n, n), dtype=bool), 1)


def human_contacts(human_state: Array, mask: Array) -> Array:
    """Pairs of real humans whose bodies overlap: [..., N, 5], [..., N] -> [..., 1] int64."""
    xp = ops(human_state)
    pos, radius = human_state[..., HUMAN.pos], human_state[..., HUMAN.radius_index]
    dist = xp.norm(pos[..., :, None, :] - pos[..., None, :, :])
    overlap = dist < radius[..., :, None] + radius[..., None, :]
    pair = mask[..., :, None] & mask[..., None, :]
    upper = xp.like(pairs_once(dist.shape[-1]), pair)
    return (overlap & pair & upper).sum((-2, -1))[..., None]


def robot_next_state(robot_state: Array, action: Array, time_step: float, kinematics: str = "holonomic") -> Array:
    """The robot moved by action rows for one step: [..., 9], [..., 2] -> [..., 9].

    Holonomic: the row is the velocity; position += velocity·Δt, velocity := velocity; radius, goal,
    v_pref and θ are kept. Unicycle: the row is (v, rotation); θ := θ + rotation, then the same move at
    the velocity v·(cos θ, sin θ) (see :func:`executed_velocity`).
    """
    xp = ops(robot_state)
    lead = lead_shape(robot_state.shape[:-1], action.shape[:-1])
    robot_state = xp.expand(robot_state, (*lead, robot_state.shape[-1]))
    velocity, heading = executed_velocity(robot_state, action, kinematics)
    pos = robot_state[..., ROBOT.pos] + velocity * time_step
    return xp.cat([pos, velocity, robot_state[..., ROBOT.kept], heading])


def constant_velocity_humans(human_state: torch.Tensor, time_step: float) -> torch.Tensor:
    """Humans moved at their current velocity for one step: [..., N, 5] -> [..., N, 5].

    Static humans have velocity 0 in the state, so they stay where they are.
    """
    pos = human_state[..., HUMAN.pos] + human_state[..., HUMAN.vel] * time_step
    return torch.cat([pos, human_state[..., HUMAN.from_vel]], dim=-1)


def shift_history(history: Array, frame: Array) -> Array:
    """Drops the oldest frame and appends ``frame``: [..., N, H, 5], [..., N, 5] -> [..., N, H, 5]."""
    return ops(history).cat([history[..., 1:, :], frame[..., None, :]], axis=-2)


def lookahead(td: TensorDictBase, actions: torch.Tensor, cfg: EnvConfig,
              humans_next: torch.Tensor | None = None) -> TensorDict:
    """Propagates observation ``td`` [*B] under K candidate robot actions (SPEC §2).

    actions: rows of the action table, [K, 2] or [*B, K, 2] (velocities, or (v, rotation) for a
    unicycle robot: ``cfg.robot.kinematics``). Humans move at constant velocity (static ones stay), or to
    ``humans_next`` [*B, N, 5] when given (the simulator's own next states, CrowdNav's query_env); the
    reward comes from :func:`step_outcome`, the history window shifts in the propagated frame.
    Returns a TensorDict [*B, K] with ("robot", "state"), ("humans", "state" | "history" | "mask" |
    "static"), "reward", "terminated" and ("info", "event" | "d_min" | "discomfort"); the human
    entries are expanded views (humans do not depend on the robot's action).
    """
    batch = td.batch_size
    k = actions.shape[-2]
    robot = td.get(("robot", "state")).unsqueeze(-2)  # [*B, 1, 9]
    humans = td.get(("humans", "state"))
    mask = td.get(("humans", "mask"))
    step = td.get("step_count").unsqueeze(-2)  # [*B, 1, 1]
    robot_next = robot_next_state(robot, actions.expand(*batch, k, 2), cfg.time_step, cfg.robot.kinematics)
    humans_next = constant_velocity_humans(humans, cfg.time_step) if humans_next is None else humans_next
    history_next = shift_history(td.get(("humans", "history")), humans_next)
    out = step_outcome(
        cfg,
        robot[..., ROBOT.pos],
        robot_next[..., ROBOT.pos],
        robot_next[..., ROBOT.goal],
        humans[..., HUMAN.pos].unsqueeze(-3),
        humans_next[..., HUMAN.pos].unsqueeze(-3),
        humans[..., HUMAN.radius_index].unsqueeze(-2),
        mask.unsqueeze(-2),
        step + 1,
    )
    n = humans.shape[-2]
    shape = (*batch, k)
    return TensorDict(
        {
            ("robot", "state"): robot_next,
            ("humans", "state"): humans_next.unsqueeze(-3).expand(*shape, n, humans.shape[-1]),
            ("humans", "history"): history_next.unsqueeze(-4).expand(*shape, *history_next.shape[-3:]),
            ("humans", "mask"): mask.unsqueeze(-2).expand(*shape, n),
            ("humans", "static"): td.get(("humans", "static")).unsqueeze(-2).expand(*shape, n),
            "step_count": (step + 1).expand(*shape, 1),
            "reward": out["reward"],
            "terminated": out["terminated"],
            ("info", "event"): out["event"],
            ("info", "d_min"): out["d_min"],
            ("info", "discomfort"): out["discomfort"],
        },
        batch_size=shape,
    )
