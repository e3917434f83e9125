"""Placing humans by hand in a reset tensordict (the simulator follows the tensordict)."""

from pathlib import Path

import torch


def place_humans(td, positions, velocities=None, goals=None, static=None, world=0):
    """Writes human positions [N, 2] (and velocities, goals, static flags) into world ``world``."""
    positions = torch.as_tensor(positions, dtype=torch.float32)
    n = positions.shape[0]
    humans = td.get(("humans", "state"))
    assert humans.shape[-2] == n, "the env must have as many humans as placed"
    humans[world, :, 0:2] = positions
    humans[world, :, 2:4] = 0.0 if velocities is None else torch.as_tensor(velocities, dtype=torch.float32)
    td.get(("humans", "goal"))[world] = positions if goals is None else torch.as_tensor(goals, dtype=torch.float32)
    if static is not None:
        td.get(("humans", "static"))[world] = torch.as_tensor(static, dtype=torch.bool)
    td.get(("humans", "history"))[world] = humans[world].unsqueeze(-2)
    return td


def set_robot(td, position, velocity=(0.0, 0.0), world=0):
    robot = td.get(("robot", "state"))
    robot[world, 0:2] = torch.as_tensor(position, dtype=torch.float32)
    robot[world, 2:4] = torch.as_tensor(velocity, dtype=torch.float32)
    return td


def action_index(env, velocity):
    """Index of the discrete action equal to ``velocity`` (vx, vy)."""
    dist = (env.actions - torch.tensor(velocity)).norm(dim=-1)
    idx = int(dist.argmin())
    assert dist[idx] < 1e-5, f"no discrete action {velocity}"
    return idx


def write_eth_ucy_stand_in(folder) -> str:
    """A small stand-in for the ETH/UCY folder (every file name of :data:`astg_rl.envs.replay.SCENES`), for
    machines without the recordings: a few people crossing a 16 m square for 40 s, observed every 10
    frames. Its counts are not the recordings' (tests of those need the real files)."""
    from pathlib import Path

    from astg_rl.envs.replay import SCENES

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for person, (start, velocity, first, last) in enumerate([((0.0, 5.0), (0.02, 0.0), 0, 1000),
                                                             ((10.0, 0.0), (0.0, 0.015), 100, 900),
                                                             ((15.0, 12.0), (-0.012, -0.004), 0, 1000),
                                                             ((2.0, 13.0), (0.0, 0.0), 200, 800)], start=1):
        rows += [(f, person, round(start[0] + velocity[0] * (f - first), 4), round(start[1] + velocity[1] * (f - first), 4))
                 for f in range(first, last + 1, 10)]
    text = "".join(f"{f}\t{p}\t{x}\t{y}\n" for f, p, x, y in sorted(rows))
    for files in SCENES.values():
        for name in files:
            (folder / name).write_text(text)
    return str(folder)


def wandb_history(path) -> list[dict[str, str]]:
    """The history rows of an offline wandb run file (``run-*.wandb``), wandb's own fields left out: the
    file is LevelDB's log format (32 KiB blocks of records, each with a 7-byte header, split records
    FIRST/MIDDLE/LAST) after a 7-byte wandb header, each record a ``wandb_internal_pb2.Record``."""
    import struct

    from wandb.proto import wandb_internal_pb2 as pb

    data, pos, block, pending, rows = Path(path).read_bytes(), 7, 32768, b"", []
    while pos + 7 <= len(data):
        left = block - pos % block
        if left < 7:  # a block's tail too short for a header is padding
            pos += left
            continue
        _, length, kind = struct.unpack("<IHB", data[pos:pos + 7])
        if length == 0 and kind == 0:
            pos += left
            continue
        chunk, pos = data[pos + 7:pos + 7 + length], pos + 7 + length
        if kind in (1, 4):  # FULL, LAST
            record = pb.Record()
            record.ParseFromString(pending + chunk if kind == 4 else chunk)
            pending = b""
            if record.WhichOneof("record_type") == "history":
                named = {item.key or "/".join(item.nested_key): item.value_json for item in record.history.item}
                rows.append({key: value for key, value in named.items() if not key.startswith("_")})
        else:  # FIRST, MIDDLE
            pending += chunk
    return rows


def log_csv_rows(run_dir) -> list[tuple[int, str, float]]:
    """(step, key, value) of every row of a run's log.csv."""
    import csv

    with open(Path(run_dir) / "log.csv", newline="") as f:
        return [(int(r["step"]), r["key"], float(r["value"])) for r in csv.DictReader(f)]


def wandb_rows(path) -> list[tuple[int, str, float]]:
    """(step, key, value) of every metric in an offline wandb run, in the order logged."""
    return [(int(row["step"]), key, float(value)) for row in wandb_history(path) for key, value in row.items()
            if key != "step"]


def same_record(logged: list[tuple[int, str, float]], csv_rows: list[tuple[int, str, float]]) -> bool:
    """Whether two (step, key, value) records hold the same rows: the same count per (step, key) and
    the same values to log.csv's 6 significant digits (wandb keeps a row's keys in an order of its own)."""
    import math
    from collections import defaultdict

    groups: dict = defaultdict(lambda: ([], []))
    for side, rows in ((0, logged), (1, csv_rows)):
        for step, key, value in rows:
            groups[step, key][side].append(value)
    for a, b in groups.values():
        if len(a) != len(b):
            return False
        for x, y in zip(sorted(a), sorted(b)):
            if not (math.isclose(x, y, rel_tol=1e-5, abs_tol=1e-9) or (math.isnan(x) and math.isnan(y))):
                return False
    return True
