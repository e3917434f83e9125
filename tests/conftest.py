import os

import pytest
import torch

os.environ.setdefault("WANDB_MODE", "disabled")
torch.set_num_threads(1)


def pytest_configure(config):
    torch.set_num_threads(1)


@pytest.fixture
def make_env():
    """Builds a CrowdNavEnv from config overrides (continuous actions unless asked otherwise)."""
    from astg_rl.envs.crowd_nav import CrowdNavEnv

    def _make(batch_size=1, **overrides):
        return CrowdNavEnv(batch_size=batch_size, **overrides)

    return _make
