title: "Mountain Car 3D from demonstrations: 1, 5 and 20 scripted episodes (30 trials)"
metric: steps
higher_is_better: false
notes: |
  Issue 28, experiment 3 (docs/several_sources.md). Mountain Car 3D with a demonstrator as the source: a scripted
  Mountain Car 2D policy (push along the velocity) recorded from uniform starts, 1, 5 and 20 episodes
  (configs/demonstrations/, `pts-torchrl record configs/mountain_car.yaml --scripted --set source.env.start=uniform
  --set engine.backend=torch --episodes N`), R_pi its tile-coded action frequency, through the paper's merged
  mapping; against PTS / PPR from a learned source (100 source episodes) and base. Seed 0, 30 trials, each run's
  seed the paper runs' of the same name. Commands (from the project root; the fused engine):

      pts-torchrl run configs/demonstrations_mountain_car.yaml --profile demos-1 --out results/demos-1
      pts-torchrl run configs/demonstrations_mountain_car.yaml --profile demos-5 --out results/demos-5
      pts-torchrl run configs/demonstrations_mountain_car.yaml --profile demos-20 --out results/demos-20
      python scripts/compare_runs.py docs/experiments/demonstrations-mountain-car-30-trials/comparison.yaml --gather

  The learned source and base: docs/experiments/mountain-car-30-trials (configs/mountain_car.yaml, paper profile, 30
  trials). Each demonstrations run took 94-98 s here (2026-12-21, load 1.7-3.9, the other core busy).
curves:
  base: [docs/experiments/mountain-car-30-trials, target-100-base]
  PTS (learned source): [docs/experiments/mountain-car-30-trials, target-100-pts]
  PPR (learned source): [docs/experiments/mountain-car-30-trials, target-100-ppr]
  PTS (1 demonstration): [results/demos-1, target-100-pts]
  PTS (5 demonstrations): [results/demos-5, target-100-pts]
  PTS (20 demonstrations): [results/demos-20, target-100-pts]
  PPR (1 demonstration): [results/demos-1, target-100-ppr]
  PPR (5 demonstrations): [results/demos-5, target-100-ppr]
  PPR (20 demonstrations): [results/demos-20, target-100-ppr]
  PTS+PPR (20 demonstrations): [results/demos-20, target-100-pts+ppr]
figures:
  pts.png: [base, PTS (learned source), PTS (1 demonstration), PTS (5 demonstrations), PTS (20 demonstrations)]
  ppr.png: [base, PPR (learned source), PPR (1 demonstration), PPR (5 demonstrations), PPR (20 demonstrations), PTS+PPR (20 demonstrations)]
questions:
  - {a: PTS (1 demonstration), b: base, test: better}
  - {a: PTS (5 demonstrations), b: base, test: better}
  - {a: PTS (20 demonstrations), b: base, test: better}
  - {a: PTS (20 demonstrations), b: PTS (learned source), test: not_worse}
  - {a: PTS (20 demonstrations), b: PTS (1 demonstration), test: better}
  - {a: PTS (1 demonstration), b: base, test: better, window: first10}
  - {a: PPR (20 demonstrations), b: base, test: better}
  - {a: PPR (20 demonstrations), b: PPR (learned source), test: not_worse}
  - {a: PTS+PPR (20 demonstrations), b: base, test: better}
