# @package _global_
# The tiniest end-to-end run (tests): a few imitation and RL episodes.
env_batch: 4                      # worlds collected in parallel
progress: false                   # no bar in tests
algorithm:
  il_episodes: 4                  # ORCA demonstrations
  il_epochs: 2                    # passes over them
  rl_episodes: 8                  # RL episodes
  updates_per_episode: 2          # updates after each collected episode
  batch_size: 16                  # transitions per update
  buffer_size: 2000               # replay memory
  target_update_episodes: 4       # target copy period
  epsilon_decay_episodes: 8       # exploration schedule
  val_every_episodes: 4           # validate twice
  val_episodes: 4                 # on 4 validation worlds
eval:
  episodes: 4                     # test episodes in the final table
  batch: 4                        # worlds per evaluation batch
checkpoint_every_episodes: 4      # last.pt often
