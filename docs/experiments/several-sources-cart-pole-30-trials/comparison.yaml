title: "Heavy Cart Pole from three sources of different quality (30 trials)"
metric: steps
higher_is_better: true
notes: |
  Issue 28, experiment 2 (docs/several_sources.md). Heavy Cart Pole (pole mass 1.0) from the Cart Pole policies
  after 5, 25 and 100 source episodes as three sources, combined by the mean rule (PTS: one Phi on the mean R_pi;
  PPR: PRQ-Learning's library), and with the 25-episode source replaced by a random policy (random Q weights,
  seed 1): is the combination at least as good as the best single source, and what does the bad one cost?
  Seed 0, 30 trials, each run's seed the paper runs' of the same name. Commands (from the project root):

      pts-torchrl run configs/several_sources_cart_pole.yaml --profile mean --out results/ss-cp-mean             # fused
      pts-torchrl run configs/several_sources_cart_pole.yaml --profile bad-source --out results/ss-cp-bad        # fused
      pts-torchrl run configs/cart_pole.yaml --profile paper --set trials=30 --set "transfer.source_episodes=[5]" \
          --set "transfer.methods=[ppr,pts,pts+ppr]" --out results/cp-5                                           # fused
      pts-torchrl run configs/several_sources_cart_pole.yaml --profile majority --set target.episodes=200 --out results/ss-cp-majority-100
      python scripts/compare_runs.py docs/experiments/several-sources-cart-pole-30-trials/comparison.yaml --gather

  The single sources after 25 and 100 episodes and base: docs/experiments/cart-pole-30-trials (configs/cart_pole.yaml,
  paper profile, 30 trials). The ensemble (majority vote; the torch path only) stops at 200 target episodes (of
  1000) and is compared with the first 200 episodes of the others.
curves:
  base: [docs/experiments/cart-pole-30-trials, target-100-base]
  PTS from 5: [results/cp-5, target-5-pts]
  PTS from 25: [docs/experiments/cart-pole-30-trials, target-25-pts]
  PTS from 100: [docs/experiments/cart-pole-30-trials, target-100-pts]
  PTS (combined 5 25 100): [results/ss-cp-mean, target-100-pts]
  PTS (combined 5 random 100): [results/ss-cp-bad, target-100-pts]
  PPR from 5: [results/cp-5, target-5-ppr]
  PPR from 25: [docs/experiments/cart-pole-30-trials, target-25-ppr]
  PPR from 100: [docs/experiments/cart-pole-30-trials, target-100-ppr]
  PPR (combined 5 25 100): [results/ss-cp-mean, target-100-ppr]
  PPR (combined 5 random 100): [results/ss-cp-bad, target-100-ppr]
  PTS+PPR from 5: [results/cp-5, target-5-pts+ppr]
  PTS+PPR from 25: [docs/experiments/cart-pole-30-trials, target-25-pts+ppr]
  PTS+PPR from 100: [docs/experiments/cart-pole-30-trials, target-100-pts+ppr]
  PTS+PPR (combined 5 25 100): [results/ss-cp-mean, target-100-pts+ppr]
  PTS+PPR (combined 5 random 100): [results/ss-cp-bad, target-100-pts+ppr]
  base (first 100): [docs/experiments/cart-pole-30-trials, target-100-base, 100]
  PTS from 5 (first 100): [results/cp-5, target-5-pts, 100]
  PTS from 25 (first 100): [docs/experiments/cart-pole-30-trials, target-25-pts, 100]
  PTS from 100 (first 100): [docs/experiments/cart-pole-30-trials, target-100-pts, 100]
  PTS combined (first 100): [results/ss-cp-mean, target-100-pts, 100]
  PTS majority vote (first 100): [results/ss-cp-majority-100, target-100-pts]
figures:
  pts.png: [base, PTS from 5, PTS from 25, PTS from 100, PTS (combined 5 25 100), PTS (combined 5 random 100)]
  ppr.png: [base, PPR from 5, PPR from 25, PPR from 100, PPR (combined 5 25 100), PPR (combined 5 random 100)]
  pts_ppr.png: [base, PTS+PPR from 5, PTS+PPR from 25, PTS+PPR from 100, PTS+PPR (combined 5 25 100), PTS+PPR (combined 5 random 100)]
  ensemble_100.png: [base (first 100), PTS from 5 (first 100), PTS from 25 (first 100), PTS from 100 (first 100), PTS combined (first 100), PTS majority vote (first 100)]
questions:
  - {a: PTS (combined 5 25 100), b: PTS from 5, test: not_worse}
  - {a: PTS (combined 5 25 100), b: PTS from 25, test: not_worse}
  - {a: PTS (combined 5 25 100), b: PTS from 100, test: not_worse}
  - {a: PTS (combined 5 random 100), b: PTS (combined 5 25 100), test: not_worse}
  - {a: PTS (combined 5 25 100), b: base, test: better}
  - {a: PPR (combined 5 25 100), b: PPR from 5, test: not_worse}
  - {a: PPR (combined 5 25 100), b: PPR from 25, test: not_worse}
  - {a: PPR (combined 5 25 100), b: PPR from 100, test: not_worse}
  - {a: PPR (combined 5 random 100), b: PPR (combined 5 25 100), test: not_worse}
  - {a: PPR (combined 5 25 100), b: base, test: better}
  - {a: PTS+PPR (combined 5 25 100), b: PTS+PPR from 5, test: not_worse}
  - {a: PTS+PPR (combined 5 25 100), b: PTS+PPR from 25, test: not_worse}
  - {a: PTS+PPR (combined 5 25 100), b: PTS+PPR from 100, test: not_worse}
  - {a: PTS+PPR (combined 5 random 100), b: PTS+PPR (combined 5 25 100), test: not_worse}
  - {a: PTS+PPR (combined 5 25 100), b: base, test: better}
  - {a: PTS majority vote (first 100), b: PTS from 5 (first 100), test: not_worse}
  - {a: PTS majority vote (first 100), b: PTS from 25 (first 100), test: not_worse}
  - {a: PTS majority vote (first 100), b: PTS from 100 (first 100), test: not_worse}
  - {a: PTS majority vote (first 100), b: base (first 100), test: better}
