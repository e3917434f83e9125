# Deep V-learning with a one-step lookahead (SPEC §2): SARL's and ASTG's schedule.
name: deep_v                      # algorithm registry name (learning/algorithms.py): deep_v or double_dqn
planner: value                    # value: argmax r + γ̄V(s'); q_topk: SG-DQN's top-k planning
top_k: 10                         # actions kept by q_topk
query_env: false                  # the lookahead's humans: false, constant velocity (SPEC §2); true, the simulator's next step (CrowdNav's query_env)
gamma: 0.9                        # discount per second at v_pref; γ̄ = γ^(Δt·v_pref) per step
imitation: true                   # start with imitation of the ORCA demonstrator
il_episodes: 3000                 # ORCA demonstrations (success or collision) for imitation
il_epochs: 50                     # passes over the demonstrations
il_lr: 0.01                       # learning rate of imitation
il_optimizer: sgd                 # imitation's optimizer: sgd with il_momentum (CrowdNav's; SPEC leaves it open), or adam
il_momentum: 0.9                  # SGD momentum of imitation (il_optimizer: sgd)
il_safety_space: 0.15             # the demonstrator's safety space (m); humans do not see the robot
keep_demonstrations: false        # RL starts with the demonstrations in the buffer, on their fixed returns (CrowdNav)
rl_episodes: 10000                # reinforcement-learning episodes
reward: null                      # the training reward, as env.reward keys ({kind: sgd3qn, ...}); null: the env's own (SPEC §1.4)
lr: 0.001                         # learning rate of RL
rl_optimizer: adam                # RL's optimizer: adam (SPEC §2), or sgd with rl_momentum (CrowdNav's trainer)
rl_momentum: 0.9                  # SGD momentum of RL (rl_optimizer: sgd)
lr_end: null                      # RL learning rate at rl_episodes, linear in the episode from lr (null: constant lr)
batch_size: 100                   # transitions per update
updates_per_episode: 100          # updates after each collected episode
buffer_size: 100000               # replay memory (transitions)
target_update_episodes: 50        # copy the target network every this many episodes
min_target_copies: null           # at least this many target copies per run: period <= rl_episodes / it (null: no floor)
sim_experience: 0                 # SG-D3QN's simulated experience: a 2nd update per batch on its top-k actions by Q (0: off)
epsilon_start: 0.5                # ε-greedy exploration at the first RL episode
epsilon_end: 0.1                  # ... and from epsilon_decay_episodes on
epsilon_decay_episodes: 4000      # linear decay length (episodes)
val_every_episodes: 1000          # validate on the fixed validation episodes this often
val_episodes: 100                 # validation episodes
val_scenarios: []                 # suite columns validated on too, each on val_episodes worlds (e.g. ["15", "20"]); []: the training world only
best_by: training_world           # best.pt: training_world, the SPEC's (success, then return, there); worst_success: the highest success in the worst of all validated worlds, then the mean return
