"""Deep V-learning: the algorithm registry, losses, imitation, the run folder and the training loop
(``astg_rl.learning.train.train``)."""

from astg_rl.learning.algorithms import (
    ALGORITHMS, DeepVConfig, DoubleDQNConfig, algorithm_config, linear_epsilon, make_loss, register_algorithm,
)
from astg_rl.learning.config import TrainConfig, train_config
from astg_rl.learning.losses import DeepVLoss, DoubleDQNLoss, TargetCopy, TargetLoss

__all__ = ["ALGORITHMS", "DeepVConfig", "DeepVLoss", "DoubleDQNConfig", "DoubleDQNLoss", "TargetCopy", "TargetLoss",
           "TrainConfig", "algorithm_config", "linear_epsilon", "make_loss", "register_algorithm", "train_config"]
