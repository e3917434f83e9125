import os

import pytest
import torch

os.environ.setdefault("WANDB_MODE", "disabled")
# the ETH/UCY recordings beside the project (../shared/data/eth_ucy) when the variable is not set
_SHARED_ETH_UCY = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "eth_ucy")
if "ASTG_RL_ETH_UCY" not in os.environ and os.path.isdir(_SHARED_ETH_UCY):
    os.environ["ASTG_RL_ETH_UCY"] = os.path.abspath(_SHARED_ETH_UCY)
if "ASTG_RL_ETH_UCY" not in os.environ:  # no recordings here: a small stand-in, so that recorded configs check
    import tempfile

    from tests.helpers import write_eth_ucy_stand_in

    os.environ["ASTG_RL_ETH_UCY"] = write_eth_ucy_stand_in(tempfile.mkdtemp(prefix="astg-eth-ucy-"))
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
