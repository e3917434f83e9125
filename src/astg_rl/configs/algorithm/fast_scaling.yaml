# The fast schedule's scaling of SPEC §2-3 (issue #11), laid over each method's own schedule by algorithm/<model>_fast.yaml.
il_episodes: 1000                 # ORCA demonstrations: x1/3 of the SPEC's 3000
il_epochs: 20                     # passes over them: 50 -> 20
rl_episodes: 1300                 # RL episodes: x0.13 of the SPEC's 10 000 (an ASTG run: 21-22 minutes here, imitation included)
updates_per_episode: 20           # updates after each collected episode: x1/5 of the SPEC's 100
epsilon_decay_episodes: 500       # exploration decays over the first 500 RL episodes: x1/8 of the SPEC's 4000
val_every_episodes: 100           # validate every 100 RL episodes (time-to-quality curves)
min_target_copies: 20             # every method copies its target at least 20 times (RGL 1 -> 20, SG-DQN 2 -> 20; ASTG/SARL keep 26)
