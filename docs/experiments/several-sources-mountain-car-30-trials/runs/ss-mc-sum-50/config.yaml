experiment: several_sources_mountain_car
profile: sum
seed: 0
trials: 30
checkpoint_every_s: 0.0
engine:
  backend: torch
  chunk_steps: 1024
  dtype: float64
  device: cpu
source:
  env:
    name: mountain_car_2d
    max_episode_steps: 5000
    start: fixed
    pole_mass: null
    level: null
  features:
    kind: tile_coding
    n_tilings: 14
    tiles_per_dim: 10
    ranges:
    - - -1.2
      - 0.6
    - - -0.07
      - 0.07
    offsets: uniform
    n_states: null
  learner:
    kind: q_lambda
    alpha: 0.0071428571428571435
    gamma: 1.0
    epsilon: 0.1
    lmbda: 0.95
    initial_value: -250.0
    trace_threshold: 0.001
    episode_end: standard
    traces: replacing
  shaping:
    kind: none
    scale: 1.0
  episodes: 100
target:
  env:
    name: mountain_car_3d
    max_episode_steps: 4000
    start: fixed
    pole_mass: null
    level: null
  features:
    kind: tile_coding
    n_tilings: 14
    tiles_per_dim: 10
    ranges:
    - - -1.2
      - 0.6
    - - -0.07
      - 0.07
    - - -1.2
      - 0.6
    - - -0.07
      - 0.07
    offsets: uniform
    n_states: null
  learner:
    kind: sarsa_lambda
    alpha: 0.014285714285714287
    gamma: 1.0
    epsilon: 0.05
    lmbda: 0.95
    initial_value: -250.0
    trace_threshold: 0.001
    episode_end: standard
    traces: replacing
  shaping:
    kind: none
    scale: 1.0
  episodes: 50
transfer:
  source_episodes:
  - 100
  methods:
  - pts
  mapping: mountain_car_3d_to_2d
  pts:
    beta: 0.03571428571428571
    static: false
    corrected_selection: false
  ppr:
    psi: 1.0
    decay: 0.99
  initial_value_overrides: {}
  sources:
  - kind: task
    episodes: null
    path: null
    trial: null
    seed: null
    mapping: mountain_car_3d_to_2d_x
  - kind: task
    episodes: null
    path: null
    trial: null
    seed: null
    mapping: mountain_car_3d_to_2d_y
  combine:
    rule: ensemble
    vote: sum
    library: prq
    tau_step: 0.05
