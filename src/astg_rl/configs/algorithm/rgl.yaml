# RGL's schedule (SPEC §3): Deep V-learning with 2000 imitation episodes and a slower target.
defaults: [deep_v]                # everything else as in algorithm/deep_v.yaml
il_episodes: 2000                 # ORCA demonstrations for imitation
target_update_episodes: 1000      # copy the target network every this many episodes
