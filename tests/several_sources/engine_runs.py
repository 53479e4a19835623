"""The target runs of a config, each driven to its end: what the several-sources equality tests compare."""
from __future__ import annotations

from pts_torchrl.experiments.blocks import drive
from pts_torchrl.experiments.engines import make_run
from pts_torchrl.experiments.experiment import Experiment


def target_results(cfg, out):
    """``{run name: (steps, returns, final Q weights)}`` of every target run of ``cfg`` (its source runs first)."""
    experiment = Experiment(cfg, out)
    experiment.write_header()
    source = [spec for spec in experiment.plan if spec.phase == "source"]
    for spec in source:
        experiment.run_one(spec)
    results = {}
    for spec in experiment.plan[len(source):]:
        run = make_run(experiment.setup(spec))
        drive(run, spec.name)
        results[spec.name] = run.results()
    return results
