# astg-train: Deep V-learning (SPEC §2) of one model on one env. Override any key on the command line.
defaults:
  - env: train_mix                # env config group (configs/env): the paper's training world
  - model: astg                   # model config group (configs/model)
  - algorithm: ${model}           # training schedule; each model has its SPEC schedule
  - logger: csv                   # csv always; logger=wandb adds wandb (offline unless logger.mode=online)
  - _self_                        # this file's keys, over the groups above
  - experiment: null              # presets such as experiment=quickstart (applied over this file); an unknown one fails
  - override hydra/job_logging: stdout  # log to the terminal, no empty train.log in the run folder
  - override hydra/help: astg     # astg-train --help: usage and examples first, the whole config behind --cfg job

seed: 0                           # seeds the worlds, the networks, exploration and sampling
env_batch: 16                     # worlds collected in parallel per collector worker (same updates per episode)
threads: 1                        # torch threads; one is fastest for these small kernels on small machines
progress: true                    # tqdm bar over training episodes
checkpoint_every_episodes: 100    # write run_dir/last.pt this often (also after imitation and at the end)
checkpoint_buffer: false          # true: last.pt also holds the replay buffer (~150 MB); false: a few MB, rebuilt by replay
keep_last: true                   # false: remove run_dir/last.pt once the run has finished (what a shipped folder holds)
compile: false                    # torch.compile the value network (measure before switching on)
bf16: false                       # bfloat16 autocast for the value network's forward passes
device: cpu                       # value network, lookahead scoring and updates (cuda, cuda:1, mps); ORCA stays on the CPU
collector:
  backend: sync                   # sync: one process; multisync / multiasync: worker processes; ray: Ray actors
  workers: 2                      # worker processes (multisync, multiasync, ray); each collects env_batch worlds a round
  ray_address: null               # ray: a running Ray cluster to join (host:6379); null: a local Ray of `workers` CPUs
eval:
  episodes: 200                   # test episodes evaluated with the best checkpoint at the end (0: skip)
  batch: 100                      # worlds per evaluation batch
  seed: 0                         # seed of the validation and test worlds (the same for every training seed)
plugins: []                       # modules imported first, so the models, layers, algorithms they register can be named here
resume: null                      # a run folder to continue from its last checkpoint (other overrides not allowed)
run_dir: ${astg_run_dir:${resume},runs/${model.name}-${env.scenario}-s${seed}-${now:%Y%m%d-%H%M%S}}  # run folder

hydra:
  run:
    dir: .                        # the trainer makes run_dir itself, once everything is checked
  callbacks:
    sweep_report:                 # at a sweep's end: name the jobs that failed (astg-train exits 2)
      _target_: astg_rl.cli.sweep.SweepReport  # reads <sweep dir>/.failed/, written by jobs on any launcher
  sweep:
    dir: runs/multirun-${now:%Y%m%d-%H%M%S}  # a sweep's folder (-m)
    subdir: ${hydra.job.num}-${model.name}-s${seed}  # one run folder per job of the sweep
  output_subdir: null             # the run folder holds our own config.yaml instead of .hydra/
  job:
    chdir: false                  # stay in the directory astg-train was started from
