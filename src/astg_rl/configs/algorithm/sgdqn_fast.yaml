# The fast schedule of SG-DQN (issue #11): its SPEC §3 schedule scaled by algorithm/fast_scaling.yaml.
defaults: [sgdqn, fast_scaling]   # algorithm/sgdqn.yaml (double DQN, top-k planning, no imitation), then the scaling
updates_per_episode: 10           # updates after each collected episode: x1/5 of SG-DQN's 50 (target period 500 -> 65 by min_target_copies)
