# Demonstrations as the source (docs/several_sources.md): Mountain Car 3D from a scripted Mountain Car 2D policy's
# recorded episodes from uniform starts (configs/demonstrations/, `pts-torchrl record configs/mountain_car.yaml
# --scripted --set source.env.start=uniform --set engine.backend=torch --episodes N`: from the fixed start every episode is the same), through
# the paper's mapping. PTS from a learned source and base: configs/mountain_car.yaml (the same seed).
# Profiles: demos-1, demos-5, demos-20 (the number of recorded episodes).
experiment: demonstrations_mountain_car
seed: 0
trials: 100
checkpoint_every_s: 600        # wall-clock seconds between checkpoints; 0 = never
engine:
  backend: fused               # fused | torch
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
  source_episodes: [100]
  methods: [ppr, pts, pts+ppr]
  mapping: mountain_car_3d_to_2d
  pts: {beta: 0.5/14, static: false, corrected_selection: false}
  ppr: {psi: 1.0, decay: 0.99}
  initial_value_overrides: {}
  sources:
    - {kind: demonstrations, path: configs/demonstrations/mountain_car_2d_scripted_1.npz}

profile: demos-1
profiles:
  demos-1: {trials: 30}
  demos-5: {trials: 30, transfer.sources: [{kind: demonstrations, path: configs/demonstrations/mountain_car_2d_scripted_5.npz}]}
  demos-20: {trials: 30, transfer.sources: [{kind: demonstrations, path: configs/demonstrations/mountain_car_2d_scripted_20.npz}]}
