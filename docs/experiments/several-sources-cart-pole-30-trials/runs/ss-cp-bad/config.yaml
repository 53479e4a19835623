experiment: several_sources_cart_pole
profile: bad-source
seed: 0
trials: 30
checkpoint_every_s: 600.0
engine:
  backend: fused
  chunk_steps: 1024
  dtype: float64
  device: cpu
source:
  env:
    name: cart_pole
    max_episode_steps: 1000
    start: fixed
    pole_mass: 0.1
    level: null
  features:
    kind: tile_coding
    n_tilings: 32
    tiles_per_dim: 10
    ranges:
    - - -2.4
      - 2.4
    - - -6.0
      - 6.0
    - - -0.20943951023931956
      - 0.20943951023931956
    - - -6.0
      - 6.0
    offsets: uniform
    n_states: null
  learner:
    kind: q_lambda
    alpha: 0.0015625
    gamma: 1.0
    epsilon: 0.05
    lmbda: 0.95
    initial_value: 0.0
    trace_threshold: 0.001
    episode_end: standard
    traces: replacing
  shaping:
    kind: cart_pole_angle
    scale: 100.0
  episodes: 100
target:
  env:
    name: cart_pole
    max_episode_steps: 1000
    start: fixed
    pole_mass: 1.0
    level: null
  features:
    kind: tile_coding
    n_tilings: 32
    tiles_per_dim: 10
    ranges:
    - - -2.4
      - 2.4
    - - -6.0
      - 6.0
    - - -0.20943951023931956
      - 0.20943951023931956
    - - -6.0
      - 6.0
    offsets: uniform
    n_states: null
  learner:
    kind: q_lambda
    alpha: 0.0015625
    gamma: 1.0
    epsilon: 0.05
    lmbda: 0.95
    initial_value: 0.0
    trace_threshold: 0.001
    episode_end: standard
    traces: replacing
  shaping:
    kind: none
    scale: 1.0
  episodes: 1000
transfer:
  source_episodes:
  - 100
  methods:
  - ppr
  - pts
  - pts+ppr
  mapping: identity
  pts:
    beta: 0.015625
    static: false
    corrected_selection: false
  ppr:
    psi: 1.0
    decay: 0.99
  initial_value_overrides:
    ppr: -1.0
    pts+ppr: -1.0
  sources:
  - kind: task
    episodes: 5
    path: null
    trial: null
    seed: null
    mapping: null
  - kind: random
    episodes: null
    path: null
    trial: null
    seed: 1
    mapping: null
  - kind: task
    episodes: 100
    path: null
    trial: null
    seed: null
    mapping: null
  combine:
    rule: mean
    vote: majority
    library: prq
    tau_step: 0.05
