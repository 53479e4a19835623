# Mario: Fig. 7 (source: level without enemies) and Figs. 8-9 (transfer to the same level with
# enemies after 10 and 100 source episodes). Parameters: SPEC section 3 (tabular, 7072 states);
# every key is explained in docs/configs.md.
experiment: mario
seed: 0
trials: 100
checkpoint_every_s: 600
engine:
  backend: fused
  chunk_steps: 1024
  dtype: float64
  device: cpu

source:                        # level seed 0, difficulty 0, no enemies; tabular Q(lambda)
  env:
    name: mario
    max_episode_steps: 3000    # 200 game seconds x 15 ticks; a time-out counts as death
    start: fixed
    level: {seed: 0, difficulty: 0, length: 256, enemies: false, gaps: false}
  features:
    kind: tabular
    n_states: 7072             # 2^4 x (21^2 + 1)
  learner:
    kind: q_lambda
    alpha: 0.01
    gamma: 0.9
    epsilon: 0.05
    lmbda: 0.5
    initial_value: 0.0
    trace_threshold: 0.001
    episode_end: standard       # or authors_code (docs/authors_code.md)
  shaping: {kind: none, scale: 1.0}
  episodes: 100

target:                        # the same level with enemies
  env:
    name: mario
    max_episode_steps: 3000
    start: fixed
    level: {seed: 0, difficulty: 0, length: 256, enemies: true, gaps: false}
  features:
    kind: tabular
    n_states: 7072
  learner:
    kind: q_lambda
    alpha: 0.01
    gamma: 0.9
    epsilon: 0.05
    lmbda: 0.5
    initial_value: 0.0
    trace_threshold: 0.001
    episode_end: standard       # or authors_code (docs/authors_code.md)
  shaping: {kind: none, scale: 1.0}
  episodes: 1000

transfer:
  source_episodes: [10, 100]
  methods: [base, ppr, pts, pts+ppr]
  mapping: mario_drop_enemies
  pts: {beta: 0.05, static: false, corrected_selection: false}
  ppr: {psi: 1.0, decay: 0.95}
  initial_value_overrides: {}

# quick (the default): 20 trials, the paper's 100 source episodes, 300 target episodes.
# Budget at ~1 M agent-steps/s on 2 cores: 20 trials x 4 methods x 2 transfers x 300 episodes x
# <= 3000 ticks (fewer once Mario dies or wins) <= 144 M steps, a few minutes; psi has decayed to
# 0.95^100 ~ 0.006 by episode 100, so 300 episodes show the jumpstart and the later ordering.
# paper: SPEC section 4 (100 trials, Mario source 100 and target 1000 episodes).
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
