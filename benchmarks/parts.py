"""What each part of a fused agent-step costs alone: Mountain Car 2D, Watkins Q(lambda), B trials (issue 26).

The parts are the fused loop's own compiled functions (``kernels/``), each run alone in a compiled loop over the
B trials and T steps of one trajectory recorded from the real loop (after ``--warmup`` chunks, so the traces and
weights are a learning agent's):

- ``env``: the physics step (``env_kernel.step``, and ``reset`` at the goal);
- ``tiles``: the tile coder (``env_kernel.features``, 14 tilings of 10 x 10);
- ``q_reads``: ``Q(x', .)`` through the lazily applied traces (``trace_kinds.values``; the loop reads once per step);
- ``choose``: epsilon-greedy with ties from the step's draws (``behaviour.epsilon_greedy``);
- ``update``: the Q(lambda) update with its trace visit, append and end (``step.q_update``; ``Q(x', .)`` given);
- ``draws``: the per-trial uniforms (``DrawStream.next_chunk``, made between chunks);
- ``loop``: the real ``FusedAgent.run_chunk`` over the same rows, for the sum to be compared with.

ns per agent-step, the best of ``--repeats`` on one thread (``loop`` on the trial threads, its CPU time too);
``sum`` is the parts' total. Compare ratios within one run (the machine is shared).

    python benchmarks/parts.py [--batch 100] [--steps 2000] [--quick] [--json]
"""
from __future__ import annotations

import argparse
import json
import resource
import time

import numba as nb
import numpy as np

from pts_torchrl.facts.draw_slots import NEXT, U_ACTION, U_EXPLORE, U_TIE
from pts_torchrl.kernels import AgentOptions, FusedAgent, make_tiles
from pts_torchrl.kernels._jit import leaf
from pts_torchrl.kernels.behaviour import epsilon_greedy, max_value
from pts_torchrl.kernels.env_kernel import features, open_trial, reset, step
from pts_torchrl.kernels.step import q_update
from pts_torchrl.kernels.trace_kinds import NOW, trial_traces, values
from pts_torchrl.trainers.draws import DrawStream

from _common import machine

OPTIONS = AgentOptions("q_lambda", alpha=0.1 / 14, gamma=1.0, lmbda=0.95, epsilon=0.1, trace_threshold=0.001)


@nb.njit
def _record(env, actions, xs):
    """Step every trial along ``actions`` ``[B, T]``, writing its features ``xs`` ``[B, T, n_t]``."""
    for b in range(actions.shape[0]):
        trial = open_trial(env, b)
        for t in range(actions.shape[1]):
            features(env, trial, xs[b, t])
            _, term = step(env, trial, actions[b, t])
            if term:
                reset(env, trial, b)


# Each part's steps run in a leaf (compiled without reference counting, as the loop's ``agent._advance``), called
# once per trial: a view made per step in a reference-counted function costs more than most parts themselves.

@leaf
def _env_trial(env, trial, b, actions):
    for t in range(actions.shape[0]):
        _, term = step(env, trial, actions[t])
        if term:
            reset(env, trial, b)


@nb.njit
def _env(env, actions):
    for b in range(actions.shape[0]):
        _env_trial(env, open_trial(env, b), b, actions[b])


@leaf
def _tiles_trial(env, trial, xs):
    for t in range(xs.shape[0]):
        features(env, trial, xs[t])


@nb.njit
def _tiles(env, xs):
    for b in range(xs.shape[0]):
        _tiles_trial(env, open_trial(env, b), xs[b])


@leaf
def _reads_trial(trb, w, xs, q):
    total = 0.0
    for t in range(xs.shape[0]):
        values(trb, w, 0, xs[t], trb.clock[NOW], q)
        total += q[0]
    return total


@nb.njit
def _reads(tr, theta, xs, q):
    total = 0.0
    for b in range(xs.shape[0]):
        total += _reads_trial(trial_traces(tr, b), theta[b], xs[b], q)
    return total


@leaf
def _choose_trial(draws, q, epsilon):
    total = 0
    for t in range(draws.shape[0]):
        u = draws[t, NEXT]
        q[0] = u[U_TIE]  # a different row each step, as the loop's
        total += epsilon_greedy(q, epsilon, u[U_EXPLORE], u[U_ACTION], u[U_TIE])
    return total


@nb.njit
def _choose(draws, q, epsilon):
    total = 0
    for b in range(draws.shape[1]):
        total += _choose_trial(draws[:, b], q, epsilon)
    return total


@leaf
def _updates_trial(trb, w, xs, actions, q, lp):
    for t in range(xs.shape[0] - 1):
        a_next = actions[t + 1]
        q_update(w, w, trb, xs[t], actions[t], -1.0, 1.0, q, a_next, q[a_next] == max_value(q), False, False, lp)


@nb.njit
def _updates(tr, theta, xs, actions, q, lp):
    """``q`` stands for ``Q(x', .)`` (read in ``q_reads``): the update, its visit, append and end alone."""
    for b in range(xs.shape[0]):
        _updates_trial(trial_traces(tr, b), theta[b], xs[b], actions[b], q, lp)


def _best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def measure(batch: int, steps: int, warmup: int, repeats: int) -> dict:
    tiles = make_tiles(14, 10, [-1.2, -0.07], [0.6, 0.07])
    agent = FusedAgent.create("mc2d", tiles, OPTIONS, batch=batch)
    st = agent.allocate(initial_value=-250.0)
    draws = DrawStream(0, batch, steps)
    agent.initial_action(st, draws.initial().numpy())
    out_steps, out_returns = np.zeros((batch, 10_000), np.int32), np.zeros((batch, 10_000))
    for _ in range(warmup):
        agent.run_chunk(st, draws.next_chunk().numpy(), 10_000, out_steps, out_returns)
        st.cursor[:] = 0
    chunk = draws.next_chunk().numpy()
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 3, (batch, steps)).astype(np.int64)
    env = agent.env.kernel(st.state.copy())
    xs = np.empty((batch, steps, tiles.n_tilings), np.int64)
    _record(env, actions, xs)
    q = np.empty(3)
    n = batch * steps

    def copies():
        return agent.env.kernel(st.state.copy()), type(st.traces)(*(a.copy() for a in st.traces)), st.theta.copy()

    parts = {}
    env_copy, _, _ = copies()
    parts["env"] = _best(lambda: _env(env_copy, actions), repeats)
    parts["tiles"] = _best(lambda: _tiles(env_copy, xs), repeats)
    parts["q_reads"] = _best(lambda: _reads(st.traces, st.theta, xs, q), repeats)
    parts["choose"] = _best(lambda: _choose(chunk, q, OPTIONS.epsilon), repeats)
    update_times = []
    for _ in range(repeats):
        _, tr, theta = copies()
        update_times.append(_best(lambda: _updates(tr, theta, xs, actions, q, agent.learner), 1))
    parts["update"] = min(update_times)
    parts["draws"] = _best(draws.next_chunk, repeats)
    loop_wall, loop_cpu = [], []
    for _ in range(repeats):
        trial_state = (st.state.copy(), st.action.copy(), st.t.copy(), st.ret.copy(), st.episodes.copy())
        traces, theta = type(st.traces)(*(a.copy() for a in st.traces)), st.theta.copy()
        run = type(st)(trial_state[0], trial_state[1], trial_state[2], trial_state[3], trial_state[4],
                       np.zeros(batch, np.int64), theta, traces, st.phi, st.phi_traces, st.psi.copy(),
                       st.initial_potential.copy(), st.library)
        cpu = resource.getrusage(resource.RUSAGE_SELF)
        start = time.perf_counter()
        agent.run_chunk(run, chunk, 10_000, out_steps.copy(), out_returns.copy())
        loop_wall.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_SELF)
        loop_cpu.append(after.ru_utime + after.ru_stime - cpu.ru_utime - cpu.ru_stime)
    ns = {name: round(seconds / n * 1e9, 1) for name, seconds in parts.items()}
    ns["sum"] = round(sum(ns.values()), 1)
    ns["loop"] = round(min(loop_wall) / n * 1e9, 1)
    ns["loop_cpu"] = round(min(loop_cpu) / n * 1e9, 1)
    return {"case": "mc2d-qlambda", "batch": batch, "steps": steps, "ns_per_agent_step": ns, **machine()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=100)
    parser.add_argument("--steps", type=int, default=2000, help="T: steps per trial (one draws chunk)")
    parser.add_argument("--warmup", type=int, default=3, help="chunks of the real loop before the trajectory")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="B = 4, T = 200, one repeat (a smoke test)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.quick:
        args.batch, args.steps, args.warmup, args.repeats = 4, 200, 1, 1
    result = measure(args.batch, args.steps, args.warmup, args.repeats)
    if args.json:
        print(json.dumps(result))
        return
    print(f"{result['case']}, B = {args.batch}, T = {args.steps} (load {result['load_1min']})")
    for name, value in result["ns_per_agent_step"].items():
        print(f"  {name:9s} {value:8.1f} ns per agent-step")


if __name__ == "__main__":
    main()
