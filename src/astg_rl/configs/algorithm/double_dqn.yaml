# Double DQN on a dueling Q-head with top-k lookahead planning (SG-DQN, SPEC §3).
defaults: [deep_v]                # the schedule keys of algorithm/deep_v.yaml, then:
name: double_dqn                  # y = r + γ̄ Q_target(s', argmax_a Q(s', a)) (1 - terminated)
planner: q_topk                   # keep the top_k actions by Q, score (r + γ̄ max Q(s') + Q) / 2
imitation: false                  # no imitation phase
updates_per_episode: 50           # updates after each collected episode
target_update_episodes: 500       # copy the target network every this many episodes
