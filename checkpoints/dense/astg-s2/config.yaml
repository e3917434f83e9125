env:
  scenario: density_mix
  n_dynamic: null
  n_static: null
  time_step: 0.25
  time_limit: 25.0
  circle_radius: 4.0
  discomfort_dist: 0.2
  history: 4
  action_mode: discrete
  n_speeds: 5
  n_headings: 16
  seed: 0
  robot:
    radius: 0.3
    v_pref: 1.0
    start: null
    goal: null
    visible: false
    kinematics: holonomic
    rotation_constraint: 1.0471975511965976
  human:
    radius: 0.3
    v_pref: 1.0
    policy: orca
    randomize_attributes: false
    v_pref_range:
    - 0.5
    - 1.5
    radius_range:
    - 0.3
    - 0.5
  orca:
    neighbor_dist: 10.0
    max_neighbors: 10
    time_horizon: 5.0
    time_horizon_obst: 5.0
    radius_margin: 0.01
  reward:
    kind: crowdnav
    success: 1.0
    collision: -0.25
    discomfort_scale: 0.5
    timeout: 0.0
    progress: 0.0
  placement:
    start_noise: 0.5
    clearance: 0.2
    static_disk_radius: 3.0
    group_disk_radius: 1.5
    jitter: 0.05
    row_spacing: 0.7
    row_gap: 1.5
    concave_radius: 1.2
    square_width: 10.0
    max_tries: 1000
    max_world_tries: 100
  recording:
    data: null
    seconds_per_frame: 0.04
    robot_distance: 8.0
    path_jitter: 1.0
    path_angle: 0.3490658503988659
    held_out: null
    max_people: null
  density:
    dynamic:
    - 5
    - 20
    static:
    - 0
    - 8
model:
  name: astg
  branches:
  - spatial
  - temporal
  spatial_mlp:
  - 128
  - 64
  spatial_layer: gat
  temporal_mlp:
  - 64
  - 32
  gru_hidden: 32
  temporal_layer: gat
  attention_mlp:
  - 100
  - 100
  value_mlp:
  - 150
  - 100
  - 100
  layer_kwargs: {}
algorithm:
  name: deep_v
  planner: value
  top_k: 10
  query_env: false
  gamma: 0.9
  imitation: true
  il_episodes: 1000
  il_epochs: 20
  il_lr: 0.01
  il_optimizer: sgd
  il_momentum: 0.9
  il_safety_space: 0.15
  keep_demonstrations: false
  rl_episodes: 1300
  reward: null
  lr: 0.001
  rl_optimizer: adam
  rl_momentum: 0.9
  lr_end: null
  batch_size: 100
  updates_per_episode: 20
  buffer_size: 100000
  target_update_episodes: 50
  min_target_copies: 20
  sim_experience: 0
  epsilon_start: 0.5
  epsilon_end: 0.1
  epsilon_decay_episodes: 500
  val_every_episodes: 100
  val_episodes: 100
  val_scenarios:
  - 15
  - 20
  best_by: worst_success
logger:
  backend: csv
  project: astg-rl
  mode: disabled
seed: 2
env_batch: 16
threads: 1
progress: false
checkpoint_every_episodes: 100
checkpoint_buffer: false
keep_last: false
compile: false
bf16: false
device: cpu
collector:
  backend: sync
  workers: 2
  ray_address: null
eval:
  episodes: 200
  batch: 100
  seed: 0
plugins: []
resume: null
run_dir: checkpoints/dense/astg-s2
