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
