"""ORCA through pyrvo (RVO2 2.0): the humans of every world, and the ORCA robot's planner.

:class:`HumanCrowd` keeps one RVO2 simulator per world holding every real human (dynamic and
static; the robot only with ``env.robot.visible``, by default it is invisible). A simulator is built
at reset and stepped. It is a
function of the tensordict: before a step, a world whose humans (mask, static flags, radii) differ
from those its simulator was built with is rebuilt, and a world whose positions or velocities differ
from what its simulator holds (a replayed, restored or edited state) gets them written back. RVO2
works in float32, as the tensordict does, so the round trip is exact.
"""

from __future__ import annotations

import numpy as np
import pyrvo
import torch

from astg_rl.config import ConfigError
from astg_rl.envs.config import EnvConfig, ORCAConfig
from astg_rl.envs.dynamics import preferred_velocity
from astg_rl.envs.state import HUMAN, ROBOT


def make_simulator(orca: ORCAConfig, time_step: float) -> "pyrvo.RVOSimulator":
    """An empty RVO2 simulator with the ORCA parameters of SPEC §1.2."""
    return pyrvo.RVOSimulator(
        time_step, orca.neighbor_dist, orca.max_neighbors, orca.time_horizon,
        orca.time_horizon_obst, 0.3, 1.0,
    )


def add_agent(sim, orca: ORCAConfig, position, velocity, radius: float, max_speed: float) -> int:
    """Adds an agent with the ORCA parameters; ``radius`` is the body radius inside RVO2."""
    return sim.add_agent(
        position, orca.neighbor_dist, orca.max_neighbors, orca.time_horizon,
        orca.time_horizon_obst, radius, max_speed, velocity,
    )


class HumanCrowd:
    """The ORCA humans of B worlds, one RVO2 simulator each.

    Arrays in and out are NumPy float32, batch-first: state [B, N, 5] (px, py, vx, vy, r),
    goal [B, N, 2], static and mask [B, N] bool, v_pref [B, N] (each human's preferred speed, with
    ``human.randomize_attributes``; None: ``human.v_pref`` for all), robot [B, 9] (the robot's state row; read only when
    ``env.robot.visible``: the robot is then one more RVO2 agent, set each step to its actual position
    and velocity, so the humans avoid it as they avoid each other; its own new velocity is unused).
    """

    def __init__(self, batch: int, n_humans: int, cfg: EnvConfig):
        self.cfg = cfg
        self.sees_robot = cfg.robot.visible
        self.robot_agent: list[int] = [-1] * batch  # the robot's RVO2 agent id per world (visible robot)
        self.sims: list = [None] * batch
        self.built = np.full((batch, n_humans, 4), np.nan, dtype=np.float32)  # mask, static, radius, v_pref
        self.agent_of: list[dict[int, int]] = [{} for _ in range(batch)]  # slot -> RVO2 agent id
        self.moving: list[list[tuple[int, int]]] = [[] for _ in range(batch)]  # (slot, agent) of dynamic humans
        self._flat: tuple[np.ndarray, np.ndarray] | None = None  # (world, slot) of every moving human
        self.held = np.full((batch, n_humans, 4), np.nan, dtype=np.float32)  # pos/vel each sim holds
        # the bytes of what every simulator was built from and holds, after the last step: a state that
        # continues the last step matches them, and needs no comparison world by world
        self._built_key: bytes | None = None
        self._held_key: bytes | None = None

    @staticmethod
    def _key(state: np.ndarray, static: np.ndarray, mask: np.ndarray, v_pref: np.ndarray | None) -> bytes:
        """The bytes of what the simulators are built from (mask, static, radius, v_pref of every human)."""
        speed = b"" if v_pref is None else v_pref.tobytes()
        return mask.tobytes() + static.tobytes() + state[..., HUMAN.radius_index].tobytes() + speed

    def _signature(self, state: np.ndarray, static: np.ndarray, mask: np.ndarray,
                   v_pref: np.ndarray | None) -> np.ndarray:
        """What a simulator is built from, per human: [..., N, 4] (mask, static, radius, v_pref)."""
        speed = np.full(mask.shape, self.cfg.human.v_pref, dtype=np.float32) if v_pref is None else v_pref
        return np.stack([mask, static, state[..., HUMAN.radius_index], speed], axis=-1).astype(np.float32)

    def build(self, b: int, state: np.ndarray, static: np.ndarray, mask: np.ndarray,
              robot: np.ndarray | None = None, v_pref: np.ndarray | None = None) -> None:
        """(Re)builds world b's simulator from its human state [N, 5] (and robot row [9], when visible;
        v_pref [N], when randomized)."""
        cfg = self.cfg
        sim = make_simulator(cfg.orca, cfg.time_step)
        agent_of = {}
        for slot in np.flatnonzero(mask):
            px, py, vx, vy, r = state[slot, HUMAN.agent].tolist()
            max_speed = 0.0 if static[slot] else (cfg.human.v_pref if v_pref is None else float(v_pref[slot]))
            agent_of[int(slot)] = add_agent(sim, cfg.orca, (px, py), (vx, vy), r + cfg.orca.radius_margin, max_speed)
        if self.sees_robot:
            px, py, vx, vy, r = robot[ROBOT.agent].tolist()
            self.robot_agent[b] = add_agent(sim, cfg.orca, (px, py), (vx, vy), r + cfg.orca.radius_margin,
                                            cfg.robot.v_pref)
        self.sims[b] = sim
        self.agent_of[b] = agent_of
        self.moving[b] = [(int(slot), agent_of[int(slot)]) for slot in np.flatnonzero(mask & ~static)]
        self._flat = None
        self.built[b] = self._signature(state, static, mask, v_pref)
        self.held[b] = state[:, HUMAN.motion]
        self._built_key = self._held_key = None

    def _write_back(self, b: int, state: np.ndarray) -> None:
        sim = self.sims[b]
        for slot, agent in self.agent_of[b].items():
            px, py, vx, vy = state[slot, HUMAN.motion].tolist()
            sim.set_agent_position(agent, (px, py))
            sim.set_agent_velocity(agent, (vx, vy))
        self.held[b] = state[:, HUMAN.motion]
        self._held_key = None

    def step(self, state: np.ndarray, goal: np.ndarray, static: np.ndarray, mask: np.ndarray,
             robot: np.ndarray | None = None, v_pref: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One ORCA step of every world; returns new positions and velocities [B, N, 2]."""
        key = self._key(state, static, mask, v_pref)
        if key != self._built_key:  # some world may differ from what its simulator was built from
            rebuild = (self._signature(state, static, mask, v_pref) != self.built).any(axis=(1, 2))
            for b in np.flatnonzero(rebuild):
                self.build(b, state[b], static[b], mask[b], None if robot is None else robot[b],
                           None if v_pref is None else v_pref[b])
            self._built_key = key
        motion = state[..., HUMAN.motion]
        if motion.tobytes() != self._held_key:  # some world may hold other positions or velocities
            for b in np.flatnonzero((motion != self.held).any(axis=(1, 2))):
                self._write_back(b, state[b])
        if self._flat is None:
            pairs = [(b, slot) for b, moving in enumerate(self.moving) for slot, _ in moving]
            self._flat = (np.array([p[0] for p in pairs], dtype=np.int64), np.array([p[1] for p in pairs], dtype=np.int64))
        speed = self.cfg.human.v_pref if v_pref is None else v_pref[..., None]
        pref = preferred_velocity(state[..., HUMAN.pos], goal, speed).tolist()
        new_vel = []
        robots = robot[:, ROBOT.motion].tolist() if self.sees_robot else None
        for b, (sim, moving, pref_b) in enumerate(zip(self.sims, self.moving, pref)):
            for slot, agent in moving:
                sim.set_agent_pref_velocity(agent, pref_b[slot])
            if robots is not None:  # where the robot is and how it moves now (ORCA reads the others' velocity)
                px, py, vx, vy = robots[b]
                agent = self.robot_agent[b]
                sim.set_agent_position(agent, (px, py))
                sim.set_agent_velocity(agent, (vx, vy))
                sim.set_agent_pref_velocity(agent, (vx, vy))
            sim.do_step()
            new_vel.extend([sim.get_agent_velocity(agent).to_tuple() for _, agent in moving])
        # RVO2 moves an agent by position += velocity * time_step in float32; the same two float32
        # operations here give its positions bit for bit (tested) at half the calls
        step = np.float32(self.cfg.time_step)
        if len(new_vel) == state.shape[0] * state.shape[1]:  # every human of every world walks
            vel = np.array(new_vel, dtype=np.float32).reshape(state.shape[:-1] + (2,))
            pos = state[..., HUMAN.pos] + vel * step
        else:
            pos, vel = state[..., HUMAN.pos].copy(), state[..., HUMAN.vel].copy()
            if new_vel:
                worlds, slots = self._flat
                vel[worlds, slots] = new_vel
                pos[worlds, slots] += vel[worlds, slots] * step
        self.held[..., HUMAN.pos] = pos
        self.held[..., HUMAN.vel] = vel
        self._held_key = self.held.tobytes()
        return pos, vel


class LinearCrowd:
    """Humans that walk straight to their goals at v_pref and avoid no one (``env.human.policy=linear``),
    CrowdNav's linear policy; static humans stay. The same interface as :class:`HumanCrowd`, and a
    function of the state alone (nothing to build)."""

    def __init__(self, batch: int, n_humans: int, cfg: EnvConfig):
        self.cfg = cfg

    def build(self, b: int, state: np.ndarray, static: np.ndarray, mask: np.ndarray,
              robot: np.ndarray | None = None, v_pref: np.ndarray | None = None) -> None:
        pass

    def step(self, state: np.ndarray, goal: np.ndarray, static: np.ndarray, mask: np.ndarray,
             robot: np.ndarray | None = None, v_pref: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """New positions and velocities [B, N, 2]: position += preferred velocity · Δt, in float32."""
        speed = self.cfg.human.v_pref if v_pref is None else v_pref[..., None]
        pref = preferred_velocity(state[..., HUMAN.pos], goal, speed)
        vel = np.where((mask & ~static)[..., None], pref, np.float32(0.0)).astype(np.float32)
        return state[..., HUMAN.pos] + vel * np.float32(self.cfg.time_step), vel


CROWDS = {"orca": HumanCrowd, "linear": LinearCrowd}  # env.human.policy -> the humans of B worlds


class ORCARobotPlanner:
    """The ORCA robot: per world, an RVO2 simulator with the robot as agent 0 and every human.

    The robot sees the humans; their preferred velocity is unknown to it and set to zero (static
    humans get max speed 0, so the robot alone avoids them). ``safety_space`` is added to every
    radius (0.15 for the imitation demonstrations, since the humans do not see the robot).
    """

    def __init__(self, cfg: EnvConfig, safety_space: float = 0.0):
        if safety_space < 0:
            raise ConfigError(f"safety_space: must be non-negative, got {safety_space!r}")
        self.cfg = cfg
        self.safety_space = safety_space
        self._sims: dict[int, tuple[tuple, object, list[int]]] = {}

    def _simulator(self, b: int, robot: list[float], humans: np.ndarray, static: np.ndarray,
                   mask: np.ndarray):
        signature = (tuple(mask.tolist()), tuple(static.tolist()), tuple(humans[:, HUMAN.radius_index].tolist()), robot[ROBOT.radius_index])
        cached = self._sims.get(b)
        if cached is not None and cached[0] == signature:
            return cached[1], cached[2]
        cfg, margin = self.cfg, self.cfg.orca.radius_margin + self.safety_space
        sim = make_simulator(cfg.orca, cfg.time_step)
        add_agent(sim, cfg.orca, tuple(robot[ROBOT.pos]), tuple(robot[ROBOT.vel]), robot[ROBOT.radius_index] + margin,
                  robot[ROBOT.v_pref_index])
        agents = []
        for slot in np.flatnonzero(mask):
            max_speed = 0.0 if static[slot] else cfg.human.v_pref
            agents.append(int(slot))
            add_agent(sim, cfg.orca, tuple(humans[slot, HUMAN.pos].tolist()), tuple(humans[slot, HUMAN.vel].tolist()),
                      float(humans[slot, HUMAN.radius_index]) + margin, max_speed)
        self._sims[b] = (signature, sim, agents)
        return sim, agents

    def velocity(self, robot_state: torch.Tensor, human_state: torch.Tensor, static: torch.Tensor,
                 mask: torch.Tensor) -> torch.Tensor:
        """Robot velocities [B, 2] for robot_state [B, 9], human_state [B, N, 5], masks [B, N]."""
        robots = robot_state.detach().cpu().numpy()
        humans = human_state.detach().cpu().numpy()
        static_np, mask_np = static.cpu().numpy(), mask.cpu().numpy()
        pref = preferred_velocity(robot_state[..., ROBOT.pos], robot_state[..., ROBOT.goal], robot_state[..., ROBOT.v_pref]).tolist()
        out = np.zeros((robots.shape[0], 2), dtype=np.float32)
        for b in range(robots.shape[0]):
            robot = robots[b].tolist()
            sim, agents = self._simulator(b, robot, humans[b], static_np[b], mask_np[b])
            sim.set_agent_position(0, tuple(robot[ROBOT.pos]))
            sim.set_agent_velocity(0, tuple(robot[ROBOT.vel]))
            sim.set_agent_pref_velocity(0, pref[b])
            for agent, slot in enumerate(agents, start=1):
                sim.set_agent_position(agent, tuple(humans[b, slot, HUMAN.pos].tolist()))
                sim.set_agent_velocity(agent, tuple(humans[b, slot, HUMAN.vel].tolist()))
                sim.set_agent_pref_velocity(agent, (0.0, 0.0))
            sim.do_step()
            out[b] = sim.get_agent_velocity(0).to_tuple()
        return torch.from_numpy(out).to(robot_state.device)
