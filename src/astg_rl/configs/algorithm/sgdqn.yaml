# SG-DQN's schedule (SPEC §3): double-DQN on the dueling Q-head, top-k planning, no imitation.
defaults: [double_dqn]            # everything as in algorithm/double_dqn.yaml
