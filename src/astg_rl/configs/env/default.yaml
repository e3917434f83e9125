# The crowd simulator of SPEC §1; every other env config starts from this one.
scenario: circle_crossing  # scenario registry name: circle_crossing, square_crossing, distributed, row3and2, concave5, train_mix
n_dynamic: null            # dynamic circle-crossing humans; null keeps the scenario's default (5)
n_static: null             # static humans; null keeps the scenario's default (distributed: 2)
time_step: 0.25            # Δt of one step (s)
time_limit: 25.0           # the episode truncates once t >= time_limit (s): 100 steps
circle_radius: 4.0         # radius of the crossing circle (m); the robot goes from (0, -R) to (0, R)
discomfort_dist: 0.2       # body gap below which a step is a discomfort step (m)
history: 4                 # frames H of human history in the observation (1 s)
action_mode: discrete      # discrete: the 81 actions of SPEC §1.5; continuous: (vx, vy) velocities
n_speeds: 5                # discrete speeds, exponentially spaced up to v_pref
n_headings: 16             # discrete headings, evenly spaced over 2π (unicycle: rotations over ±rotation_constraint)
seed: 0                    # base seed: episode i of a phase is a function of (seed, phase, i)
robot:
  radius: 0.3              # body radius (m)
  v_pref: 1.0              # preferred and maximum speed (m/s)
  start: null              # start position [x, y]; null means (0, -circle_radius)
  goal: null               # goal position [x, y]; null means (0, circle_radius)
  visible: false           # true: the humans' ORCA sees the robot at its actual velocity (CrowdNav's visible setting)
  kinematics: holonomic    # holonomic: moves along any (vx, vy); unicycle: turns by at most rotation_constraint, then moves along its heading
  rotation_constraint: 1.0471975511965976  # unicycle: the largest turn per step (rad; π/3 as in CrowdNav's RGL and SG-D3QN)
human:
  radius: 0.3              # body radius (m)
  v_pref: 1.0              # preferred and maximum speed (m/s); static humans have 0
  policy: orca             # orca: RVO2 among the humans (SPEC §1.2); linear: straight to the goal, avoiding no one
  randomize_attributes: false  # true: each dynamic human's v_pref and radius drawn per world from the ranges below
  v_pref_range: [0.5, 1.5] # randomize_attributes: v_pref ~ U(low, high) (CrowdNav's range, m/s)
  radius_range: [0.3, 0.5] # randomize_attributes: radius ~ U(low, high) (CrowdNav's range, m)
orca:
  neighbor_dist: 10.0      # RVO2 neighbour search distance (m)
  max_neighbors: 10        # RVO2 neighbours considered per agent
  time_horizon: 5.0        # RVO2 agent-agent horizon (s)
  time_horizon_obst: 5.0   # RVO2 obstacle horizon (s)
  radius_margin: 0.01      # added to every body radius inside RVO2 (m)
reward:
  kind: crowdnav           # reward registry: crowdnav (SPEC §1.4) or sgd3qn (SG-D3QN's dense reward; see RewardConfig)
  success: 1.0             # reward for reaching the goal
  collision: -0.25         # reward for touching a human
  discomfort_scale: 0.5    # discomfort reward is (d_min - discomfort_dist) * scale * time_step
  timeout: 0.0             # reward when the time runs out
  progress: 0.0            # x the distance to the goal gained in each step (SG-D3QN: 0.2)
placement:
  start_noise: 0.5         # each start coordinate gets U(-noise, noise) * v_pref (m)
  clearance: 0.2           # extra gap between bodies when placing starts and goals (m)
  static_disk_radius: 3.0  # distributed static humans lie uniform in this disk (m)
  group_disk_radius: 1.5   # formation centres lie uniform in this disk (m)
  jitter: 0.05             # each formation member moves by U(-jitter, jitter) per axis (m)
  row_spacing: 0.7         # centre spacing inside a row of row3and2 (m)
  row_gap: 1.5             # distance between the two rows of row3and2 (m)
  concave_radius: 1.2      # half-circle radius of concave5 (m)
  square_width: 10.0       # square_crossing: starts on one half of this square, goals on the other (m)
  max_tries: 1000          # redraws per human or formation before the whole world is drawn again
  max_world_tries: 100     # whole-world draws (same episode stream) before placement fails with an error
recording:                 # recorded pedestrians: the eth, hotel, univ, zara1, zara2 scenarios (docs/real-crowds.md)
  data: null               # folder of the ETH/UCY text files; null: the ASTG_RL_ETH_UCY environment variable
  seconds_per_frame: 0.04  # seconds per frame number (ETH/UCY: 10 frames between observations, 0.4 s)
  robot_distance: 8.0      # the robot's start to goal (m), across the scene's main flow, as the circle's 2 × 4 m
  path_jitter: 1.0         # the path's centre is drawn within this distance of the walked area's centre (m)
  path_angle: 0.3490658503988659  # the path turns by at most this away from square to the main flow (rad; 20°)
  held_out: null           # scenario eth_ucy_loo: the scene left out of training (eth, hotel, univ, zara1, zara2)
  max_people: null         # null: every recorded person; K: only the K nearest the robot, in K slots (a cut: cheaper, changes results)
density:                   # scenario density_mix: each world draws its crowd from these ranges (the rest of the slots masked)
  dynamic: [5, 20]         # dynamic (circle-crossing) humans per world, lowest and highest, inclusive
  static: [0, 8]           # static (distributed) humans per world, lowest and highest, inclusive
