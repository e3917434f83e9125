"""Deep V-learning: the algorithm registry, losses, imitation, the run folder and the training loop
(``astg_rl.learning.train.train``). Names are imported on first use (the registry and the configs
without torch)."""

from astg_rl.lazy import lazy_exports

_EXPORTS = {
    **{name: "algorithms" for name in ("ALGORITHMS", "DeepVConfig", "DoubleDQNConfig", "algorithm_config",
                                       "linear_epsilon", "make_loss", "register_algorithm")},
    "TrainConfig": "config", "train_config": "config",
    **{name: "losses" for name in ("DeepVLoss", "DoubleDQNLoss", "TargetCopy", "TargetLoss")},
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
