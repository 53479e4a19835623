# Several sources (docs/several_sources.md): Heavy Cart Pole from three sources of different quality, the Cart
# Pole policies after 5, 25 and 100 source episodes; profile bad-source replaces the 25-episode one by a random
# policy (random Q weights). The single sources are configs/cart_pole.yaml's (the same seed).
experiment: several_sources_cart_pole
seed: 0
trials: 100
checkpoint_every_s: 600
engine:
  backend: fused               # fused | torch; the ensemble rule runs on the torch path
  chunk_steps: 1024
  dtype: float64               # float32 | float64 (the ensemble profile: float32, 32 x 11^4 features per table)
  device: cpu

source:                        # standard Cart Pole, Q(lambda) + static shaping
  env:
    name: cart_pole
    max_episode_steps: 1000    # truncation (SPEC decision)
    start: fixed               # all zeros
    pole_mass: 0.1
  features:
    kind: tile_coding
    n_tilings: 32
    tiles_per_dim: 10
    # x, xdot, theta (radians: +-12 degrees), thetadot
    ranges: [[-2.4, 2.4], [-6.0, 6.0], [-0.20943951023931956, 0.20943951023931956], [-6.0, 6.0]]
    offsets: uniform
  learner:
    kind: q_lambda
    alpha: 0.05/32
    gamma: 1.0
    epsilon: 0.05
    lmbda: 0.95
    initial_value: 0.0
    trace_threshold: 0.001
    episode_end: standard       # or authors_code (docs/authors_code.md)
  shaping: {kind: cart_pole_angle, scale: 100.0}   # Phi(s) = 100 (pi - |theta|)
  episodes: 100

target:                        # Heavy Cart Pole (pole mass 1.0), Q(lambda)
  env:
    name: cart_pole
    max_episode_steps: 1000
    start: fixed
    pole_mass: 1.0
  features:
    kind: tile_coding
    n_tilings: 32
    tiles_per_dim: 10
    ranges: [[-2.4, 2.4], [-6.0, 6.0], [-0.20943951023931956, 0.20943951023931956], [-6.0, 6.0]]
    offsets: uniform
  learner:
    kind: q_lambda
    alpha: 0.05/32
    gamma: 1.0
    epsilon: 0.05
    lmbda: 0.95
    initial_value: 0.0
    trace_threshold: 0.001
    episode_end: standard       # or authors_code (docs/authors_code.md)
  shaping: {kind: none, scale: 1.0}
  episodes: 1000

transfer:
  source_episodes: [100]
  methods: [ppr, pts, pts+ppr]
  mapping: identity
  pts: {beta: 0.5/32, static: false, corrected_selection: false}
  ppr: {psi: 1.0, decay: 0.99}
  initial_value_overrides: {ppr: -1.0, pts+ppr: -1.0}
  sources:
    - {kind: task, episodes: 5}
    - {kind: task, episodes: 25}
    - {kind: task, episodes: 100}
  combine: {rule: mean, vote: majority, library: prq, tau_step: 0.05}

profile: mean
profiles:
  mean: {trials: 30}
  majority: {trials: 30, engine.backend: torch, engine.dtype: float32, transfer.combine.rule: ensemble, transfer.methods: [pts]}
  bad-source: {trials: 30, transfer.sources: [{kind: task, episodes: 5}, {kind: random, seed: 1}, {kind: task, episodes: 100}]}
