# SG-DQN's schedule (SPEC §3): double-DQN on the dueling Q-head, top-k planning, no imitation, trained as
# SG-D3QN trains it: its dense reward and its simulated experience (evaluation reports the SPEC's metrics).
defaults: [double_dqn]            # everything as in algorithm/double_dqn.yaml
sim_experience: 5                 # SG-D3QN's simulated experience: a 2nd update per batch on the top 5 actions by Q
reward:                           # SG-D3QN trains on its own dense reward (its crowd_sim.py, run_experiments_tsrl.sh)
  kind: sgd3qn                    # summed discomfort of every close human on every step, plus the events' rewards
  success: 0.25                   # arrival (re_arrival)
  collision: -0.25                # collision (re_collision)
  discomfort_scale: 1.0           # x the summed (gap - discomfort_dist) of the humans closer than it (safe_weight)
  progress: 0.2                   # x the distance to the goal gained in the step (goal_weight)
