title: "Mountain Car 3D from two sources: the single mappings x -> x and x -> y (30 trials)"
metric: steps
higher_is_better: false
notes: |
  Issue 28, experiment 1 (docs/several_sources.md). The two halves of the paper's ambiguous Mountain Car 2D -> 3D
  mapping (footnote 3) as two sources of one Mountain Car 2D policy (100 source episodes), against the merged
  mapping of the paper and base; seed 0, 30 trials, every run's seed the paper runs' of the same name (so base is
  the same run). Commands (from the project root):

      pts-torchrl run configs/several_sources_mountain_car.yaml --profile mean --out results/ss-mc-mean      # fused, 1000 episodes
      pts-torchrl run configs/several_sources_mountain_car.yaml --profile majority --set target.episodes=50 --out results/ss-mc-majority-50
      pts-torchrl run configs/several_sources_mountain_car.yaml --profile rank --set target.episodes=50 --set checkpoint_every_s=0 --out results/ss-mc-rank-50
      pts-torchrl run configs/several_sources_mountain_car.yaml --profile sum --set target.episodes=50 --set checkpoint_every_s=0 --out results/ss-mc-sum-50
      python scripts/compare_runs.py docs/experiments/several-sources-mountain-car-30-trials/comparison.yaml --gather

  The merged mapping and base: docs/experiments/mountain-car-30-trials (configs/mountain_car.yaml, paper profile,
  30 trials). The ensemble rule (one Q and one Phi per source, actions by a vote) runs on the torch path only, at
  about 18 minutes per 50 episodes of 30 trials here: its runs stop at 50 target episodes (of 1000), so they are
  compared with the first 50 episodes of the others. Run on 2026-12-21 on this 2-core machine (load 1.7-3.4): the
  mean profile 102 s (fused), majority 50 episodes 18.5 min (torch path, the other core busy); rank and sum side by
  side, one torch thread each (OMP_NUM_THREADS=1), sum 23.0 min and rank 25.0 min (load about 2).
curves:
  base: [docs/experiments/mountain-car-30-trials, target-100-base]
  PTS (merged mapping): [docs/experiments/mountain-car-30-trials, target-100-pts]
  PPR (merged mapping): [docs/experiments/mountain-car-30-trials, target-100-ppr]
  PTS+PPR (merged mapping): [docs/experiments/mountain-car-30-trials, target-100-pts+ppr]
  PTS (mean of x and y): [results/ss-mc-mean, target-100-pts]
  PPR (library of x and y): [results/ss-mc-mean, target-100-ppr]
  PTS+PPR (mean and library): [results/ss-mc-mean, target-100-pts+ppr]
  base (first 50): [docs/experiments/mountain-car-30-trials, target-100-base, 50]
  PTS merged (first 50): [docs/experiments/mountain-car-30-trials, target-100-pts, 50]
  PTS mean (first 50): [results/ss-mc-mean, target-100-pts, 50]
  PTS majority vote (first 50): [results/ss-mc-majority-50, target-100-pts]
  PTS rank vote (first 50): [results/ss-mc-rank-50, target-100-pts]
  PTS sum vote (first 50): [results/ss-mc-sum-50, target-100-pts]
figures:
  pts.png: [base, PTS (merged mapping), PTS (mean of x and y)]
  ppr.png: [base, PPR (merged mapping), PPR (library of x and y), PTS+PPR (merged mapping), PTS+PPR (mean and library)]
  ensemble_50.png: [base (first 50), PTS merged (first 50), PTS mean (first 50), PTS majority vote (first 50), PTS rank vote (first 50), PTS sum vote (first 50)]
questions:
  - {a: PTS (mean of x and y), b: base, test: better}
  - {a: PTS (mean of x and y), b: PTS (merged mapping), test: not_worse}
  - {a: PTS (mean of x and y), b: PTS (merged mapping), test: not_worse, window: last10pct}
  - {a: PPR (library of x and y), b: base, test: better}
  - {a: PPR (library of x and y), b: PPR (merged mapping), test: not_worse}
  - {a: PTS+PPR (mean and library), b: PTS+PPR (merged mapping), test: not_worse}
  - {a: PTS majority vote (first 50), b: base (first 50), test: better}
  - {a: PTS rank vote (first 50), b: base (first 50), test: better}
  - {a: PTS sum vote (first 50), b: base (first 50), test: better}
  - {a: PTS majority vote (first 50), b: PTS merged (first 50), test: not_worse}
  - {a: PTS rank vote (first 50), b: PTS merged (first 50), test: not_worse}
  - {a: PTS sum vote (first 50), b: PTS merged (first 50), test: not_worse}
  - {a: PTS majority vote (first 50), b: PTS mean (first 50), test: not_worse}
