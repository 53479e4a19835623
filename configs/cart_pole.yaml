# Cart Pole: Fig. 4 (standard Cart Pole source with static angle shaping) and Figs. 5-6
# (transfer Cart Pole -> Heavy Cart Pole after 25 and 100 source episodes). Parameters: SPEC
# section 3; every key is explained in docs/configs.md. Step sizes are per tiling.
experiment: cart_pole
seed: 0
trials: 100
checkpoint_every_s: 600
engine:
  backend: fused
  chunk_steps: 1024
  dtype: float32               # float32 | float64; float32 keeps Heavy CP at B = 100 under 3 GB (32 x 11^4 features: Q, Phi and the source table are 375 MB each)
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
  source_episodes: [25, 100]
  methods: [base, ppr, pts, pts+ppr]
  mapping: identity
  pts: {beta: 0.5/32, static: false, corrected_selection: false}
  ppr: {psi: 1.0, decay: 0.99}
  initial_value_overrides: {ppr: -1.0, pts+ppr: -1.0}

# quick (the default): 20 trials, the paper's 100 source episodes, 300 target episodes.
# Budget at ~1 M agent-steps/s on 2 cores: 20 trials x 4 methods x 2 transfers x 300 episodes x
# ~400 steps balanced (capped at 1000) ~ 19 M steps, plus 20 x 100 x <= 1000 source steps.
# 300 episodes keep PPR's early lead and its psi decay (0.99^300 ~ 0.05) inside the window.
# paper: SPEC section 4 (100 trials, CP 100 and Heavy CP 1000 episodes).
profile: quick
profiles:
  quick:
    trials: 20
    source.episodes: 100
    target.episodes: 300
  paper:
    trials: 100
    source.episodes: 100
    target.episodes: 1000
