# The sarl schedule: Deep V-learning as in SPEC §2.
defaults: [deep_v]                # everything as in algorithm/deep_v.yaml
