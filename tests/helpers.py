"""Placing humans by hand in a reset tensordict (the simulator follows the tensordict)."""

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
