# Mountain Car: Fig. 1 (MC2D source curve) and Figs. 2-3 (transfer MC2D -> MC3D after 25 and
# 100 source episodes). Parameters: SPEC section 3; every key is explained in docs/configs.md.
# Step sizes are per tiling ("0.1/14" = 0.1 over 14 tilings); initial_value is a Q value.
experiment: mountain_car
seed: 0
trials: 100
checkpoint_every_s: 600        # wall-clock seconds between checkpoints; 0 = never
engine:
  backend: fused               # fused (numba) | torch
  chunk_steps: 1024            # T of the uniform-draw chunks torch.rand((T, B, 2, 6))
  dtype: float64               # float32 | float64
  device: cpu                  # cpu | cuda | cuda:N

source:                        # Mountain Car 2D, Watkins Q(lambda)
  env:
    name: mountain_car_2d
    max_episode_steps: 5000    # truncation (SPEC decision)
    start: fixed               # fixed (-0.5, 0) | uniform x ~ U[-0.6, -0.4]
  features:
    kind: tile_coding
    n_tilings: 14
    tiles_per_dim: 10
    ranges: [[-1.2, 0.6], [-0.07, 0.07]]          # x, v
    offsets: uniform
  learner:
    kind: q_lambda
    alpha: 0.1/14
    gamma: 1.0
    epsilon: 0.1
    lmbda: 0.95
    initial_value: -250.0
    trace_threshold: 0.001
    episode_end: standard       # or authors_code (docs/authors_code.md)
  shaping: {kind: none, scale: 1.0}
  episodes: 100

target:                        # Mountain Car 3D, SARSA(lambda)
  env:
    name: mountain_car_3d
    max_episode_steps: 4000    # truncation (RL-Library)
    start: fixed               # fixed valley floor + offset in [-0.005, 0.005) | uniform x, y ~ U[-1.2, 0.4)
  features:
    kind: tile_coding
    n_tilings: 14
    tiles_per_dim: 10
    ranges: [[-1.2, 0.6], [-0.07, 0.07], [-1.2, 0.6], [-0.07, 0.07]]   # x, v_x, y, v_y
    offsets: uniform
  learner:
    kind: sarsa_lambda
    alpha: 0.2/14
    gamma: 1.0
    epsilon: 0.05
    lmbda: 0.95
    initial_value: -250.0
    trace_threshold: 0.001
    episode_end: standard       # or authors_code (docs/authors_code.md)
  shaping: {kind: none, scale: 1.0}
  episodes: 1000

transfer:
  source_episodes: [25, 100]
  methods: [base, ppr, pts, pts+ppr]
  mapping: mountain_car_3d_to_2d
  pts: {beta: 0.5/14, static: false, corrected_selection: false}
  ppr: {psi: 1.0, decay: 0.99}
  initial_value_overrides: {}

# quick (the default): 20 trials, the paper's 100 source episodes, 200 target episodes.
# Budget at ~1 M agent-steps/s on 2 cores: target steps ~ trials x methods x transfers x
# episodes x mean steps = 20 x 4 x 2 x 200 x ~800 (MC3D episodes start near the 4000 cap and fall
# to a few hundred) ~ 26 M steps, plus 20 x 100 x ~300 source steps: well under a few minutes.
# paper: SPEC section 4 (100 trials, MC2D 100 and MC3D 1000 episodes).
profile: quick
profiles:
  quick:
    trials: 20
    source.episodes: 100
    target.episodes: 200
  paper:
    trials: 100
    source.episodes: 100
    target.episodes: 1000
