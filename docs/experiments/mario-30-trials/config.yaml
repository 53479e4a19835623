experiment: mario
profile: paper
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
    name: mario
    max_episode_steps: 3000
    start: fixed
    pole_mass: null
    level:
      seed: 0
      difficulty: 0
      length: 256
      enemies: false
      gaps: false
  features:
    kind: tabular
    n_tilings: 1
    tiles_per_dim: 10
    ranges: []
    offsets: uniform
    n_states: 7072
  learner:
    kind: q_lambda
    alpha: 0.01
    gamma: 0.9
    epsilon: 0.05
    lmbda: 0.5
    initial_value: 0.0
    trace_threshold: 0.001
    episode_end: standard
    traces: replacing
  shaping:
    kind: none
    scale: 1.0
  episodes: 100
target:
  env:
    name: mario
    max_episode_steps: 3000
    start: fixed
    pole_mass: null
    level:
      seed: 0
      difficulty: 0
      length: 256
      enemies: true
      gaps: false
  features:
    kind: tabular
    n_tilings: 1
    tiles_per_dim: 10
    ranges: []
    offsets: uniform
    n_states: 7072
  learner:
    kind: q_lambda
    alpha: 0.01
    gamma: 0.9
    epsilon: 0.05
    lmbda: 0.5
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
  - 10
  - 100
  methods:
  - base
  - ppr
  - pts
  - pts+ppr
  mapping: mario_drop_enemies
  pts:
    beta: 0.05
    static: false
    corrected_selection: false
  ppr:
    psi: 1.0
    decay: 0.95
  initial_value_overrides: {}
  sources: []
  combine:
    rule: mean
    vote: majority
    library: prq
    tau_step: 0.05
