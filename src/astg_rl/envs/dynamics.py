"""Robot kinematics, separation, reward and the one-step lookahead (SPEC §1.4-1.5, §2).

One outcome function, :func:`step_outcome`, decides collision, goal, discomfort, timeout and the
reward. The simulator calls it with ORCA-moved humans; :func:`lookahead` calls it with
constant-velocity humans for K candidate robot velocities. All functions work over any leading
batch dims (``()``, ``[B]``, ``[B, K]``, ...).
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict, TensorDictBase

from astg_rl.envs.config import EnvConfig
from astg_rl.envs.frames import wrap_angle
from astg_rl.envs.rewards import REWARDS, StepEvents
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


def executed_velocity(robot_state: torch.Tensor, action: torch.Tensor,
                      kinematics: str = "holonomic") -> tuple[torch.Tensor, torch.Tensor]:
    """(velocity [..., 2], heading [..., 1]) the robot [..., 9] moves with under action rows [..., 2].

    Holonomic: the row is the velocity and the heading θ is kept. Unicycle: the row is (v, rotation);
    the robot turns first, θ' = θ + rotation (in [−π, π)), then moves at v along θ' (CrowdNav's order).
    """
    lead = torch.broadcast_shapes(robot_state.shape[:-1], action.shape[:-1])
    theta = robot_state[..., ROBOT.theta].expand(*lead, 1)
    if kinematics == "holonomic":
        return action.expand(*lead, 2), theta
    heading = wrap_angle(theta + action[..., 1:2])
    return action[..., 0:1] * torch.cat([torch.cos(heading), torch.sin(heading)], dim=-1), heading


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


def preferred_velocity(position: torch.Tensor, goal: torch.Tensor, v_pref: torch.Tensor | float) -> torch.Tensor:
    """goal − position, scaled down to length v_pref when longer (SPEC §1.2). [..., 2]."""
    delta = goal - position
    dist = delta.norm(dim=-1, keepdim=True)
    v_pref = torch.as_tensor(v_pref, dtype=delta.dtype)
    scale = torch.where(dist > v_pref, v_pref / dist.clamp_min(1e-12), torch.ones_like(dist))
    return delta * scale


def clip_speed(velocity: torch.Tensor, v_max: float) -> torch.Tensor:
    """Scales velocities [..., 2] whose norm exceeds ``v_max`` down to ``v_max``."""
    speed = velocity.norm(dim=-1, keepdim=True)
    return velocity * torch.where(speed > v_max, v_max / speed.clamp_min(1e-12), torch.ones_like(speed))


def closest_approach(rel_start: torch.Tensor, rel_end: torch.Tensor) -> torch.Tensor:
    """Distance from the origin to the segment rel_start → rel_end. [..., 2] -> [...]."""
    seg = rel_end - rel_start
    seg_sq = (seg * seg).sum(-1)
    t = -(rel_start * seg).sum(-1) / seg_sq.clamp_min(1e-12)
    t = torch.where(seg_sq > 0, t.clamp(0.0, 1.0), torch.zeros_like(t))
    return (rel_start + t.unsqueeze(-1) * seg).norm(dim=-1)


def step_outcome(
    cfg: EnvConfig,
    robot_pos: torch.Tensor,
    robot_pos_next: torch.Tensor,
    goal: torch.Tensor,
    human_pos: torch.Tensor,
    human_pos_next: torch.Tensor,
    human_radius: torch.Tensor,
    human_mask: torch.Tensor,
    step_next: torch.Tensor,
) -> dict[str, torch.Tensor]:
    """The outcome of one step (SPEC §1.4), over any leading dims ``*L``.

    Shapes in: robot_pos, robot_pos_next, goal [*L, 2]; human_pos, human_pos_next [*L, N, 2];
    human_radius, human_mask [*L, N]; step_next [*L, 1] (step count after the step).
    Out: reward [*L, 1] float, event [*L] int64 (EVENT_*), d_min [*L, 1] (+inf without humans),
    discomfort [*L, 1] bool (the step is a discomfort step: no other event and d_min below the
    discomfort distance), terminated, truncated [*L, 1] bool.
    Order: timeout → collision → goal → discomfort → nothing. ``cfg`` is the env's config (the lookahead
    passes one with the reward it estimates); the reward is the registered reward ``cfg.reward.kind``
    (:data:`astg_rl.envs.rewards.REWARDS`) plus ``cfg.reward.progress`` × the distance to the goal gained.
    """
    gap = closest_approach(human_pos - robot_pos.unsqueeze(-2), human_pos_next - robot_pos_next.unsqueeze(-2))
    gap = gap - human_radius - cfg.robot.radius
    gap = torch.where(human_mask, gap, torch.full_like(gap, math.inf))
    if gap.shape[-1] > 0:
        d_min = gap.min(dim=-1, keepdim=True).values
    else:
        d_min = torch.full((*gap.shape[:-1], 1), math.inf, dtype=gap.dtype)
    timeout, d_min = torch.broadcast_tensors(step_next >= cfg.max_steps, d_min)
    collision = ~timeout & (d_min < 0)
    reached = (robot_pos_next - goal).norm(dim=-1, keepdim=True) < cfg.robot.radius
    success = ~timeout & ~collision & reached
    discomfort = ~timeout & ~collision & ~success & (d_min < cfg.discomfort_dist)
    events = StepEvents(gap=gap, d_min=d_min, success=success, collision=collision, timeout=timeout,
                        discomfort=discomfort)
    reward = REWARDS[cfg.reward.kind](cfg, events)
    if cfg.reward.progress:  # the distance to the goal gained in the step
        gained = (robot_pos - goal).norm(dim=-1, keepdim=True) - (robot_pos_next - goal).norm(dim=-1, keepdim=True)
        reward = reward + cfg.reward.progress * gained
    event = torch.full(d_min.shape, EVENT_NONE, dtype=torch.int64)
    event = torch.where(success, EVENT_SUCCESS, event)
    event = torch.where(collision, EVENT_COLLISION, event)
    event = torch.where(timeout, EVENT_TIMEOUT, event)
    return {
        "reward": reward,
        "event": event.squeeze(-1),
        "d_min": d_min,
        "discomfort": discomfort,
        "terminated": collision | success,
        "truncated": timeout,
    }


def human_contacts(human_state: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Pairs of real humans whose bodies overlap: [..., N, 5], [..., N] -> [..., 1] int64."""
    pos, radius = human_state[..., HUMAN.pos], human_state[..., HUMAN.radius_index]
    dist = (pos.unsqueeze(-2) - pos.unsqueeze(-3)).norm(dim=-1)
    overlap = dist < radius.unsqueeze(-1) + radius.unsqueeze(-2)
    pair = mask.unsqueeze(-1) & mask.unsqueeze(-2)
    upper = torch.ones(dist.shape[-2:], dtype=torch.bool).triu(1)
    return (overlap & pair & upper).sum(dim=(-2, -1)).unsqueeze(-1)


def robot_next_state(robot_state: torch.Tensor, action: torch.Tensor, time_step: float,
                     kinematics: str = "holonomic") -> torch.Tensor:
    """The robot moved by action rows for one step: [..., 9], [..., 2] -> [..., 9].

    Holonomic: the row is the velocity; position += velocity·Δt, velocity := velocity; radius, goal,
    v_pref and θ are kept. Unicycle: the row is (v, rotation); θ := θ + rotation, then the same move at
    the velocity v·(cos θ, sin θ) (see :func:`executed_velocity`).
    """
    lead = torch.broadcast_shapes(robot_state.shape[:-1], action.shape[:-1])
    robot_state = robot_state.expand(*lead, robot_state.shape[-1])
    velocity, heading = executed_velocity(robot_state, action, kinematics)
    pos = robot_state[..., ROBOT.pos] + velocity * time_step
    return torch.cat([pos, velocity, robot_state[..., ROBOT.kept], heading], dim=-1)


def constant_velocity_humans(human_state: torch.Tensor, time_step: float) -> torch.Tensor:
    """Humans moved at their current velocity for one step: [..., N, 5] -> [..., N, 5].

    Static humans have velocity 0 in the state, so they stay where they are.
    """
    pos = human_state[..., HUMAN.pos] + human_state[..., HUMAN.vel] * time_step
    return torch.cat([pos, human_state[..., HUMAN.from_vel]], dim=-1)


def shift_history(history: torch.Tensor, frame: torch.Tensor) -> torch.Tensor:
    """Drops the oldest frame and appends ``frame``: [..., N, H, 5], [..., N, 5] -> [..., N, H, 5]."""
    return torch.cat([history[..., 1:, :], frame.unsqueeze(-2)], dim=-2)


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
