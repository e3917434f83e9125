# The fast schedule of RGL (issue #11): its SPEC §3 schedule scaled by algorithm/fast_scaling.yaml.
defaults: [rgl, fast_scaling]     # algorithm/rgl.yaml, then the fast scaling
il_episodes: 667                  # ORCA demonstrations: x1/3 of RGL's 2000 (its target period 1000 -> 65 by min_target_copies)
