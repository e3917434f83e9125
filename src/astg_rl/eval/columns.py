"""The suite's columns (``configs/suite.yaml``): each a scenario of a given crowd, labelled as the tables
show it; and the names of the backends its jobs run on. Torch-free, so that ``astg-eval --scenarios``
and ``algorithm.val_scenarios`` are checked before the simulator is imported; :mod:`astg_rl.eval.suite`
evaluates them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from astg_rl.config import CONFIG_DIR, ConfigError, read_yaml, register_schema, typed
from astg_rl.envs.config import EnvConfig
from astg_rl.envs.registry import SCENARIOS

JOB_BACKENDS = ("local", "ray", "submitit")  # where the suite's jobs run (astg-eval --backend)


@register_schema
@dataclass(frozen=True)
class SuiteScenario:
    label: str  # column name in the tables
    scenario: str  # scenario registry name
    n_dynamic: int | None  # None: the scenario's own (a recording's people)
    n_static: int | None
    group: str  # "dynamic", "static" (Table I), "complex" (Table II) or "real" (recorded people)
    env: dict = dataclasses.field(default_factory=dict)  # env keys the column sets, nested (a recording: human.policy)

    def episodes(self, cfg: EnvConfig, asked: int) -> int:
        """The column's test episodes: ``asked``, or fewer when the scenario has fewer distinct worlds (a
        recording: one per start moment)."""
        count = getattr(SCENARIOS[self.scenario], "world_count", None)
        return asked if count is None else min(asked, count(cfg))


def load_suite(name: str = "paper") -> tuple[SuiteScenario, ...]:
    """The suite ``name`` of ``configs/suite.yaml``, its columns typed and checked; ConfigError naming
    the entry that is not a column."""
    suites = read_yaml(CONFIG_DIR / "suite.yaml", "suite")
    if name not in suites:
        raise ConfigError(f"suite: unknown suite {name!r}; known: {sorted(suites)}")
    entries = suites[name]
    if not isinstance(entries, list):
        raise ConfigError(f"suite.{name}: must be a list of columns, got {entries!r}")
    columns = tuple(typed(SuiteScenario, entry, f"suite.{name}[{i}]") for i, entry in enumerate(entries))
    labels = [c.label for c in columns]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"suite.{name}: a label is used twice in {labels}")
    return columns


PAPER_SUITE = load_suite("paper")
REAL_SUITE = load_suite("real")  # the ETH/UCY scenes (issue #41)
DENSE_SUITE = load_suite("dense")  # beyond the paper's densities (issue #42)
SUITES = {"paper": PAPER_SUITE, "real": REAL_SUITE, "dense": DENSE_SUITE}
SCENARIO_LABELS = [s.label for suite in SUITES.values() for s in suite]


def select_scenarios(labels: list[str] | None, flag: str = "--scenarios") -> list[SuiteScenario]:
    """The columns with these labels, a suite's name standing for all of its columns (``real``: the five
    ETH/UCY scenes); the paper's nine when none. ConfigError naming ``flag`` for an unknown label."""
    if not labels:
        return list(PAPER_SUITE)
    unknown = [label for label in labels if label not in SCENARIO_LABELS and label not in SUITES]
    if unknown:
        raise ConfigError(f"{flag}: unknown {unknown}; known: {SCENARIO_LABELS} or a suite, {sorted(SUITES)}")
    wanted = {c.label for label in labels for c in SUITES.get(label, ())} | set(labels)
    return [s for suite in SUITES.values() for s in suite if s.label in wanted]


def suite_column(label: str) -> SuiteScenario:
    """The suite column of this label (ConfigError for none)."""
    for suite in SUITES.values():
        for column in suite:
            if column.label == label:
                return column
    raise ConfigError(f"suite column {label!r}: none; known: {SCENARIO_LABELS}")
