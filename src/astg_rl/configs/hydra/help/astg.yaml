# astg-train --help: a short usage with the common overrides first; the whole config is behind --cfg job
app_name: astg-train                # the command's name in the help
header: |                           # what the command does
  astg-train: train a crowd-navigation policy (Deep V-learning, SPEC §2) from configs/train.yaml; any key can be
  overridden as key=value. A wrong key or value stops the run before anything is written, in one line.
footer: |                           # where the rest is
  The whole composed config, every key with its value: astg-train --cfg job [overrides]   (docs/training.md)
  Hydra's own flags: astg-train --hydra-help
template: |                         # the help's layout ($APP_CONFIG_GROUPS: the groups and their options)
  ${hydra.help.header}
  == Examples ==
    astg-train experiment=quickstart                     # ASTG for a few minutes, then its test table
    astg-train model=sarl seed=1                         # another model and seed (each model has its SPEC schedule)
    astg-train experiment=fast model=rgl                 # the fast schedule of the shipped policies
    astg-train model.spatial_layer=gatv2 env=density_mix # swap a graph layer; train on every crowd density
    astg-train resume=runs/<run folder>                  # continue a killed run, exactly
    astg-train -m model=sarl,rgl seed=0,1                # a sweep (hydra/launcher=joblib|submitit_local|ray|slurm)
    astg-train experiment=smoke logger=wandb             # log to wandb too (offline unless logger.mode=online)

  == Common keys ==
    seed, run_dir, env_batch, device (cpu, cuda), algorithm.rl_episodes, algorithm.val_scenarios,
    eval.episodes, logger.mode, plugins=[my_module], resume, keep_last, progress

  == Config groups (group=option) ==
  $APP_CONFIG_GROUPS

  ${hydra.help.footer}
