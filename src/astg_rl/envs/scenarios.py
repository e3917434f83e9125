"""Scenario registry: how the humans of one episode are placed (SPEC §1.2-1.3).

A scenario turns a NumPy generator into a :class:`World` (dynamic starts and goals, static
positions). Every scenario has ``n`` circle-crossing dynamic humans; its static humans are placed
after them with the same clearance test against every start and goal already placed (the robot's
included). A human that cannot be placed within ``max_tries`` draws makes the whole world be drawn
again from the episode's own stream (:func:`sample_world`); a crowd that never fits raises
:class:`PlacementError`.

Add a scenario with a subclass of :class:`Scenario` and :func:`register_scenario` (the table,
:data:`SCENARIOS`, lives in :mod:`astg_rl.envs.registry`, which the env config reads).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from astg_rl.config import ConfigError
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.registry import SCENARIOS, register_scenario


class PlacementError(RuntimeError):
    """The scenario could not place its humans within the allowed number of tries."""


@dataclass(frozen=True)
class World:
    """One episode's initial layout, in metres, world frame.

    dynamic_start, dynamic_goal: [n, 2]; static_position: [m, 2]; with ``human.randomize_attributes``,
    dynamic_radius and dynamic_v_pref [n] (else None: every human has ``human.radius``, ``human.v_pref``).
    A recorded world (:mod:`astg_rl.envs.replay`) also gives the robot's own ``robot_start`` and
    ``robot_goal``, which slots hold a person (``mask`` [n]), their ``velocity`` [n, 2] and recorded past
    (``history`` [n, H, 4]: px, py, vx, vy), the episode's ``plan`` and the recorded ``person`` each slot
    shows [n]; None elsewhere (the config's
    start and goal, everyone present, at rest, the start repeated as the past).
    """

    dynamic_start: np.ndarray
    dynamic_goal: np.ndarray
    static_position: np.ndarray
    dynamic_radius: np.ndarray | None = None
    dynamic_v_pref: np.ndarray | None = None
    robot_start: tuple[float, float] | None = None
    robot_goal: tuple[float, float] | None = None
    mask: np.ndarray | None = None
    velocity: np.ndarray | None = None
    history: np.ndarray | None = None
    plan: object | None = None
    person: np.ndarray | None = None


def human_attributes(rng: np.random.Generator, cfg: EnvConfig, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(radius [n], v_pref [n]) of the dynamic humans: drawn from ``human.radius_range`` and
    ``human.v_pref_range`` with ``human.randomize_attributes`` (before any position, from the episode's
    stream, as CrowdNav's ``sample_random_attributes``), else ``human.radius`` and ``human.v_pref``
    for all, drawing nothing."""
    h = cfg.human
    if not h.randomize_attributes:
        return np.full(n, h.radius), np.full(n, h.v_pref)
    v_pref = rng.uniform(*h.v_pref_range, size=n)
    radius = rng.uniform(*h.radius_range, size=n)
    return radius, v_pref


def _world(cfg: EnvConfig, start, goal, static, radius, v_pref) -> World:
    if not cfg.human.randomize_attributes:
        return World(start, goal, static)
    return World(start, goal, static, radius.astype(np.float32), v_pref.astype(np.float32))


class _Occupied:
    """Points already placed (starts and goals) with the radius of the body standing there."""

    def __init__(self) -> None:
        self.points = np.zeros((0, 2))
        self.radii = np.zeros(0)

    def add(self, points: np.ndarray, radius: float) -> None:
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        self.points = np.concatenate([self.points, points])
        self.radii = np.concatenate([self.radii, np.full(len(points), radius)])

    def free(self, candidates: np.ndarray, radius: float, clearance: float) -> np.ndarray:
        """Which candidates [D, k, 2] (D draws of k bodies each) keep ``radius + r_other + clearance``
        from every placed point: [D] bool."""
        gaps = np.linalg.norm(candidates[:, :, None, :] - self.points[None, None], axis=-1)
        return (gaps >= radius + self.radii + clearance).all(axis=(1, 2))


def _first_free(draw, occupied: _Occupied, radius: float, cfg: EnvConfig) -> np.ndarray | None:
    """Rejection sampling in chunks: ``draw(d)`` gives d candidate groups [d, k, 2]; returns the
    first free group [k, 2] within ``max_tries`` draws, or None. Taking the first free draw of a
    chunk of i.i.d. draws is the same distribution as redrawing one at a time."""
    tries = cfg.placement.max_tries
    while tries > 0:
        chunk = min(_CHUNK, tries)
        candidates = draw(chunk)
        ok = occupied.free(candidates, radius, cfg.placement.clearance)
        if ok.any():
            return candidates[int(ok.argmax())]
        tries -= chunk
    return None


_CHUNK = 16  # candidate draws per vectorised rejection round


class Scenario:
    """Base scenario: circle-crossing dynamic humans and no static ones."""

    name = "circle_crossing"
    default_dynamic = 5
    default_static = 0
    fixed_static: int | None = None  # formations have a fixed size

    def counts(self, cfg: EnvConfig) -> tuple[int, int]:
        """(n_dynamic, n_static) for this config."""
        n = self.default_dynamic if cfg.n_dynamic is None else cfg.n_dynamic
        m = self.default_static if cfg.n_static is None else cfg.n_static
        return n, m

    def check_counts(self, cfg: EnvConfig) -> None:
        if self.fixed_static is not None and cfg.n_static not in (None, self.fixed_static):
            raise ConfigError(
                f"env.n_static: scenario {self.name!r} has exactly {self.fixed_static} static "
                f"humans, got {cfg.n_static}"
            )
        if self.fixed_static is None and self.default_static == 0 and cfg.n_static:
            raise ConfigError(
                f"env.n_static: scenario {self.name!r} has no static humans; use 'distributed' "
                f"for {cfg.n_static} static humans"
            )

    def test_scenario(self, cfg: EnvConfig) -> str:
        """The scenario a run trained in this one is tested on (its own; a leave-one-out scenario: the
        scene it leaves out)."""
        return self.name

    def sample_episode(self, rng: np.random.Generator, cfg: EnvConfig, phase: str, episode: int) -> World:
        """Episode ``episode`` of ``phase`` from its own generator ``rng``: :meth:`sample` (a scenario whose
        worlds depend on the index itself, as a recording's start moments do, overrides this)."""
        return self.sample(rng, cfg)

    def sample(self, rng: np.random.Generator, cfg: EnvConfig) -> World:
        n, m = self.counts(cfg)
        occupied = _Occupied()
        occupied.add(np.array([cfg.robot_start, cfg.robot_goal]), cfg.robot.radius)
        radius, v_pref = human_attributes(rng, cfg, n)
        start, goal = _circle_crossing(rng, cfg, n, occupied, self.name, radius, v_pref)
        static = self.place_static(rng, cfg, m, occupied)
        return _world(cfg, start, goal, static, radius, v_pref)

    def place_static(
        self, rng: np.random.Generator, cfg: EnvConfig, m: int, occupied: _Occupied
    ) -> np.ndarray:
        return np.zeros((0, 2))


def _circle_crossing(
    rng: np.random.Generator, cfg: EnvConfig, n: int, occupied: _Occupied, name: str, radius: np.ndarray,
    v_pref: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """SPEC §1.2: start on the circle plus noise (× the human's v_pref), goal the mirror point;
    rejection on clearance (with each human's radius)."""

    def draw(d: int) -> np.ndarray:
        angle = rng.uniform(0.0, 2.0 * math.pi, size=d)
        jitter = rng.uniform(-noise, noise, size=(d, 2))
        return (cfg.circle_radius * np.stack([np.cos(angle), np.sin(angle)], -1) + jitter)[:, None]

    starts = np.zeros((n, 2))
    for i in range(n):
        r, noise = float(radius[i]), cfg.placement.start_noise * float(v_pref[i])
        start = _first_free(draw, occupied, r, cfg)
        if start is None:
            raise PlacementError(
                f"scenario {name!r}: could not place dynamic human {i + 1} of {n} after "
                f"{cfg.placement.max_tries} tries on a {cfg.circle_radius} m circle; "
                f"lower env.n_dynamic"
            )
        starts[i] = start[0]
        occupied.add(np.concatenate([start, -start]), r)
    return starts, -starts


def _uniform_in_disk(rng: np.random.Generator, radius: float, d: int) -> np.ndarray:
    """d points [d, 2] uniform in the disk of ``radius`` around the origin."""
    rho = radius * np.sqrt(rng.uniform(size=d))
    phi = rng.uniform(0.0, 2.0 * math.pi, size=d)
    return np.stack([rho * np.cos(phi), rho * np.sin(phi)], -1)


def _robot_axes(cfg: EnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """Unit vector along the robot's start→goal axis, and its left perpendicular."""
    along = np.asarray(cfg.robot_goal, dtype=float) - np.asarray(cfg.robot_start, dtype=float)
    along = along / max(np.linalg.norm(along), 1e-9)
    across = np.array([along[1], -along[0]])  # (0, 1) -> (1, 0): rows lie along x
    return along, across


class SquareCrossing(Scenario):
    """`square_crossing` (CrowdNav's square crossing): each dynamic human starts at a uniform point of one
    half of a ``square_width`` square around the origin (left or right, by a fair coin) and walks to a
    uniform point of the other half; rejection on clearance against every start and goal placed."""

    name = "square_crossing"

    def sample(self, rng: np.random.Generator, cfg: EnvConfig) -> World:
        n, _ = self.counts(cfg)
        occupied = _Occupied()
        occupied.add(np.array([cfg.robot_start, cfg.robot_goal]), cfg.robot.radius)
        radius, v_pref = human_attributes(rng, cfg, n)
        width = cfg.placement.square_width

        def half(side: float):  # d points [d, 1, 2] in the half x·side >= 0 of the square
            return lambda d: np.stack([rng.uniform(size=d) * width / 2 * side,
                                       (rng.uniform(size=d) - 0.5) * width], -1)[:, None]

        starts, goals = np.zeros((n, 2)), np.zeros((n, 2))
        for i in range(n):
            r = float(radius[i])
            side = -1.0 if rng.uniform() > 0.5 else 1.0
            for name, out, draw in (("start", starts, half(side)), ("goal", goals, half(-side))):
                point = _first_free(draw, occupied, r, cfg)
                if point is None:
                    raise PlacementError(
                        f"scenario {self.name!r}: could not place the {name} of dynamic human {i + 1} of {n} "
                        f"after {cfg.placement.max_tries} tries in a {width} m square; lower env.n_dynamic "
                        f"or widen env.placement.square_width")
                out[i] = point[0]
                occupied.add(point, r)
        return _world(cfg, starts, goals, np.zeros((0, 2)), radius, v_pref)


class Distributed(Scenario):
    """`distributed` (DS): m static humans, each uniform in a disk around the origin."""

    name = "distributed"
    default_static = 2

    def place_static(self, rng, cfg, m, occupied):
        r = cfg.human.radius
        out = np.zeros((m, 2))
        for j in range(m):
            pos = _first_free(lambda d: _uniform_in_disk(rng, cfg.placement.static_disk_radius, d)[:, None],
                              occupied, r, cfg)
            if pos is None:
                raise PlacementError(
                    f"scenario {self.name!r}: could not place static human {j + 1} of {m} after "
                    f"{cfg.placement.max_tries} tries in a {cfg.placement.static_disk_radius} m "
                    f"disk; lower env.n_static"
                )
            out[j] = pos[0]
            occupied.add(pos, r)
        return out


class Formation(Scenario):
    """A rigid group of static humans: offsets around a centre drawn in a disk, then jittered."""

    fixed_static = 5
    default_static = 5

    def offsets(self, cfg: EnvConfig) -> np.ndarray:
        """Member offsets [m, 2] from the group centre, world frame."""
        raise NotImplementedError

    def place_static(self, rng, cfg, m, occupied):
        r, p = cfg.human.radius, cfg.placement
        offsets = self.offsets(cfg)

        def draw(d: int) -> np.ndarray:
            centres = _uniform_in_disk(rng, p.group_disk_radius, d)
            return centres[:, None] + offsets + rng.uniform(-p.jitter, p.jitter, size=(d, *offsets.shape))

        members = _first_free(draw, occupied, r, cfg)
        if members is None:
            raise PlacementError(
                f"scenario {self.name!r}: could not place the formation after {p.max_tries} "
                f"tries; lower env.n_dynamic or env.placement.clearance"
            )
        occupied.add(members, r)
        return members


class Row3And2(Formation):
    """`row3and2` (RO): a row of 3 nearer the robot's start and a row of 2 behind it.

    Rows run perpendicular to the start–goal axis; members ``row_spacing`` apart; rows
    ``row_gap`` apart along the axis, symmetric about the group centre.
    """

    name = "row3and2"

    def offsets(self, cfg):
        along, across = _robot_axes(cfg)
        p = cfg.placement
        rows = []
        for count, side in ((3, -0.5), (2, 0.5)):
            for k in range(count):
                lateral = (k - (count - 1) / 2.0) * p.row_spacing
                rows.append(lateral * across + side * p.row_gap * along)
        return np.asarray(rows)


class Concave5(Formation):
    """`concave5` (CO): 5 humans on a half circle opening towards the robot's start (a cup)."""

    name = "concave5"

    def offsets(self, cfg):
        along, across = _robot_axes(cfg)
        phi = np.linspace(0.0, math.pi, 5)
        radius = cfg.placement.concave_radius
        return radius * (np.cos(phi)[:, None] * across + np.sin(phi)[:, None] * along)


class TrainMix(Distributed):
    """The paper's training scenario: 5 dynamic humans + 2 `distributed` static ones."""

    name = "train_mix"
    default_dynamic = 5
    default_static = 2


class DensityMix(Distributed):
    """`density_mix`: each world draws its crowd size, ``env.density.dynamic`` circle crossers and
    ``env.density.static`` distributed static humans (inclusive ranges, uniform, from the episode's own
    stream), in the slots of the ranges' maxima (dynamic first); the slots a world leaves empty are
    masked. One batch thus mixes every density, as one tensor."""

    name = "density_mix"

    def counts(self, cfg: EnvConfig) -> tuple[int, int]:
        return cfg.density.dynamic[1], cfg.density.static[1]

    def check_counts(self, cfg: EnvConfig) -> None:
        for key, value in (("env.n_dynamic", cfg.n_dynamic), ("env.n_static", cfg.n_static)):
            if value is not None:
                raise ConfigError(f"{key}: scenario 'density_mix' draws its crowd sizes from env.density.dynamic "
                                  f"and env.density.static; leave {key} unset, got {value}")

    def check_largest(self, cfg: EnvConfig) -> None:
        """PlacementError naming the keys when the ranges' largest crowd does not fit (a few worlds of
        it, each with its whole-world redraws), before any run starts."""
        largest = dataclasses.replace(cfg, density=dataclasses.replace(
            cfg.density, dynamic=(cfg.density.dynamic[1],) * 2, static=(cfg.density.static[1],) * 2))
        for episode in range(3):
            rng = np.random.default_rng([cfg.seed, 99, episode])
            for attempt in range(cfg.placement.max_world_tries):
                try:
                    self.sample(rng, largest)
                    break
                except PlacementError as err:
                    if attempt == cfg.placement.max_world_tries - 1:
                        raise PlacementError(
                            f"env.density: the largest crowd, {cfg.density.dynamic[1]} dynamic and "
                            f"{cfg.density.static[1]} static humans, cannot be placed ({err}); lower "
                            f"env.density.dynamic or env.density.static, or widen env.circle_radius") from None

    def sample(self, rng: np.random.Generator, cfg: EnvConfig) -> World:
        (low_n, high_n), (low_m, high_m) = cfg.density.dynamic, cfg.density.static
        n, m = int(rng.integers(low_n, high_n + 1)), int(rng.integers(low_m, high_m + 1))
        occupied = _Occupied()
        occupied.add(np.array([cfg.robot_start, cfg.robot_goal]), cfg.robot.radius)
        radius, v_pref = human_attributes(rng, cfg, n)
        start, goal = _circle_crossing(rng, cfg, n, occupied, self.name, radius, v_pref)
        static = self.place_static(rng, cfg, m, occupied)

        def slots(values: np.ndarray, count: int, fill: float = 0.0) -> np.ndarray:
            out = np.full((count, *values.shape[1:]), fill, dtype=values.dtype)
            out[:len(values)] = values
            return out

        mask = np.zeros(high_n + high_m, dtype=bool)
        mask[:n], mask[high_n:high_n + m] = True, True
        world = _world(cfg, slots(start, high_n), slots(goal, high_n), slots(static, high_m), slots(radius, high_n,
                       cfg.human.radius), slots(v_pref, high_n, cfg.human.v_pref))
        return dataclasses.replace(world, mask=mask)


for _cls in (Scenario, SquareCrossing, Distributed, Row3And2, Concave5, TrainMix, DensityMix):
    register_scenario(_cls)

PHASES: dict[str, int] = {"train": 0, "val": 1, "test": 2, "imitation": 3}  # disjoint seed streams


def episode_rng(seed: int, phase: str, episode: int) -> np.random.Generator:
    """The generator of episode ``episode`` of ``phase``: disjoint streams per phase and episode."""
    if phase not in PHASES:
        raise ConfigError(f"phase: unknown phase {phase!r}; known: {sorted(PHASES)}")
    return np.random.default_rng([seed, PHASES[phase], episode])


def sample_world(cfg: EnvConfig, phase: str, episode: int) -> World:
    """The fixed world of episode ``episode`` of ``phase`` under ``cfg``.

    When a human cannot be placed (``placement.max_tries`` draws), the whole world is drawn again from
    the same episode stream, up to ``placement.max_world_tries`` times (as CrowdNav redraws until a
    world fits): the world stays a function of (seed, phase, episode), and a world that fits at the
    first draw is unchanged. A crowd that fails every redraw raises :class:`PlacementError`.
    """
    return draw_world(cfg, phase, episode)[0]


def draw_world(cfg: EnvConfig, phase: str, episode: int) -> tuple[World, int]:
    """:func:`sample_world` and the number of whole-world draws it took (1 when the first one fits)."""
    scenario, rng = SCENARIOS[cfg.scenario], episode_rng(cfg.seed, phase, episode)
    tries = cfg.placement.max_world_tries
    for attempt in range(1, tries + 1):
        try:
            return scenario.sample_episode(rng, cfg, phase, episode), attempt
        except PlacementError as err:
            if attempt == tries:
                raise PlacementError(f"{err} (episode {episode} of {phase!r}, {tries} whole-world draws)") from None
    raise AssertionError("unreachable")

