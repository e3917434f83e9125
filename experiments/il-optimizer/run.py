"""Does the imitation optimizer decide whether a fast-schedule ASTG freezes? (issue #11 follow-up)

For one seed: the fast schedule's demonstrations (1000 ORCA episodes), fitted for 20 epochs with
batch 100 as the trainer does, once with Adam lr 0.01 (the trainer's choice until this experiment;
SPEC §2 gives the lr, not the optimizer) and once with SGD lr 0.01, momentum 0.9 (CrowdNav's choice,
the default since); then the greedy
lookahead policy of each fit on the 100 validation worlds, and the fit's loss.

    .venv/bin/python experiments/il-optimizer/run.py SEED   # prints one JSON line per optimizer
"""

import json
import sys
import time

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from astg_rl.config import CONFIG_DIR
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.eval.rollout import evaluate_policy
from astg_rl.learning import imitation
from astg_rl.learning.config import train_config
from astg_rl.learning.factories import eval_env_config, make_value_net
from astg_rl.policies.lookahead import LookaheadActor

torch.set_num_threads(1)
seed = int(sys.argv[1])
with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
    raw = compose("train", overrides=["experiment=fast", "model=astg", f"seed={seed}"])
cfg = train_config(OmegaConf.to_container(raw, resolve=True))
alg = cfg.algorithm
discount = cfg.env.step_discount(alg.gamma)
data = imitation.collect_demonstrations(cfg.env, alg.il_episodes, discount, batch_size=cfg.env_batch,
                                        safety_space=alg.il_safety_space, phase="imitation")
for name, optimizer in (("adam", "adam"), ("sgd_momentum", "sgd")):
    torch.manual_seed(seed)
    model = make_value_net(cfg)
    losses = []
    start = time.perf_counter()
    imitation.fit_imitation(model, data, alg.il_epochs, alg.il_lr, alg.batch_size, seed,
                            on_epoch=lambda epoch, mse: losses.append(round(mse, 5)), optimizer=optimizer,
                            momentum=0.9)
    fit_s = time.perf_counter() - start
    val = evaluate_policy(eval_env_config(cfg), lambda env: LookaheadActor.for_env(model, env, alg.gamma),
                          alg.val_episodes, "val", cfg.eval.batch, alg.gamma)
    print(json.dumps({"seed": seed, "optimizer": name, "fit_s": round(fit_s), "il_loss": losses[-5:],
                      "val_success": val["success"], "val_collision": val["collision"],
                      "val_timeout": val["timeout"], "val_t_weighted": val["t_weighted"]}), flush=True)
