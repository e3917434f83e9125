# @package _global_
# A few-minute ASTG run on a laptop-sized budget: the README's main job.
algorithm:
  il_episodes: 200                # ORCA demonstrations
  il_epochs: 10                   # passes over them
  rl_episodes: 200                # RL episodes
  updates_per_episode: 20         # updates after each collected episode
  epsilon_decay_episodes: 100     # a short exploration schedule
  val_every_episodes: 100         # validate twice
  val_episodes: 50                # on 50 fixed validation worlds
eval:
  episodes: 200                   # test episodes in the final table
checkpoint_every_episodes: 100    # last.pt twice during RL
