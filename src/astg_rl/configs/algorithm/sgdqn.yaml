# SG-DQN's schedule (SPEC §3): double-DQN on the dueling Q-head, top-k planning, no imitation.
defaults: [deep_v]                # everything else as in algorithm/deep_v.yaml
loss: double_dqn                  # y = r + γ̄ Q_target(s', argmax_a Q(s', a)) (1 - terminated)
planner: q_topk                   # keep the top 10 actions by Q, score (r + γ̄V(s') + Q) / 2
imitation: false                  # no imitation phase
updates_per_episode: 50           # updates after each collected episode
target_update_episodes: 500       # copy the target network every this many episodes
