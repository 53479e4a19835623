# Several sources (docs/several_sources.md): Mountain Car 3D from the two single mappings of Brys et al. 2015's
# footnote 3 (x -> x and x -> y) as two sources, in each combination rule. The merged ambiguous mapping and base are
# configs/mountain_car.yaml (the same seed). Profiles: mean (one Phi on the mean R_pi; PPR reuses one source per
# episode, PRQ-Learning's choice), majority / rank / sum (the ensemble: one Phi and one Q per source, a vote).
experiment: several_sources_mountain_car
seed: 0
trials: 100
checkpoint_every_s: 600        # wall-clock seconds between checkpoints; 0 = never
engine:
  backend: fused               # fused | torch; the ensemble rule runs on the torch path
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
  methods: [base, ppr, pts, pts+ppr]
  mapping: mountain_car_3d_to_2d
  pts: {beta: 0.5/14, static: false, corrected_selection: false}
  ppr: {psi: 1.0, decay: 0.99}
  initial_value_overrides: {}
  sources:
    - {kind: task, mapping: mountain_car_3d_to_2d_x}
    - {kind: task, mapping: mountain_car_3d_to_2d_y}
  combine: {rule: mean, vote: majority, library: prq, tau_step: 0.05}

profile: mean
profiles:
  mean: {trials: 30}
  majority: {trials: 30, engine.backend: torch, transfer.combine.rule: ensemble, transfer.combine.vote: majority, transfer.methods: [pts]}
  rank: {trials: 30, engine.backend: torch, transfer.combine.rule: ensemble, transfer.combine.vote: rank, transfer.methods: [pts]}
  sum: {trials: 30, engine.backend: torch, transfer.combine.rule: ensemble, transfer.combine.vote: sum, transfer.methods: [pts]}
