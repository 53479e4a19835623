"""Where a fused run's time goes, by compiled function: ``perf`` samples of a live run, named (issue 26).

A run of a ``throughput.py`` case (the config's production engine, B trials) is advanced for ``--warmup``
seconds, then sampled by ``perf record`` for ``--seconds``; the report lists each function's share of the
samples, the numba-compiled ones by their Python names (``kernels.traces.values``). perf cannot name JIT code
by itself: the run is compiled afresh into a temporary numba cache (the cached builds keep no object code, a
few minutes on two cores) and writes ``/tmp/perf-<pid>.map`` from each compiled library's object file, the
symbol table perf reads for JIT code. Code LLVM inlined into its caller counts as the caller's.

Needs Linux ``perf`` and ``nm`` (binutils). ``--threads 1`` (the default) samples one trial thread, so the
shares are per agent-step of one core.

    python benchmarks/profile_run.py --case mario-qlambda-pts
    python benchmarks/profile_run.py --case mc2d-qlambda --seconds 10 --top 15
"""
from __future__ import annotations

import argparse
import gc
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent
CASES = ("mc2d-qlambda", "mc3d-sarsa-pts-ppr", "heavy-cartpole-qlambda-pts", "mario-qlambda-pts")


def python_name(symbol: str) -> str:
    """``pts_torchrl.kernels.traces.values`` of numba's mangled ``_ZN11pts_torchrl7kernels6traces6valuesB3v44...``
    (the length-prefixed names up to the ABI tag); other symbols as they are."""
    if not symbol.startswith("_ZN"):
        return symbol
    parts, i = [], 3
    while i < len(symbol) and symbol[i].isdigit():
        digits = re.match(r"\d+", symbol[i:]).group()
        i += len(digits)
        parts.append(symbol[i:i + int(digits)])
        i += int(digits)
    return ".".join(parts).replace("pts_torchrl.", "") or symbol


def write_perf_map(path: Path) -> int:
    """One line ``ADDRESS SIZE NAME`` per function of every numba library compiled in this process."""
    from numba.core.dispatcher import Dispatcher

    lines, seen = [], set()
    for obj in gc.get_objects():
        if not isinstance(obj, Dispatcher):
            continue
        for cres in obj.overloads.values():
            library = cres.library
            if id(library) in seen:
                continue
            seen.add(id(library))
            try:
                elf = library._get_compiled_object()  # numba keeps it for builds it compiled, not loaded ones
            except RuntimeError:
                continue
            with tempfile.NamedTemporaryFile(suffix=".o") as obj_file:
                obj_file.write(elf)
                obj_file.flush()
                table = subprocess.run(["nm", "-S", "--defined-only", obj_file.name], capture_output=True,
                                       text=True, check=True).stdout
            symbols = [(int(a, 16), int(s, 16), n) for a, s, kind, n in
                       (row.split() for row in table.splitlines() if len(row.split()) == 4) if kind in "tTwW"]
            base = next((entry - a for a, _, n in symbols if (entry := library.get_pointer_to_function(n))), None)
            if base is not None:
                lines += [f"{base + a:x} {s:x} {python_name(n)}\n" for a, s, n in symbols]
    path.write_text("".join(lines))
    return len(lines)


def perf_map(pid: int | str) -> Path:
    """Where perf looks for the symbols of process ``pid``'s JIT code."""
    return Path(f"/tmp/perf-{pid}.map")


def child(case: str, warmup: float, seconds: float, ready: Path) -> None:
    """Build and advance the run; after the warm-up write the perf map and ``ready``, then run ``seconds`` more."""
    sys.path.insert(0, str(HERE))
    import throughput

    run = throughput.build(case, 100)
    run.advance(warmup)
    write_perf_map(perf_map(os.getpid()))
    start = time.perf_counter()
    written = ready.with_suffix(".tmp")
    written.write_text(str(os.getpid()))
    written.replace(ready)  # whole, so the parent never reads a half-written pid
    steps = run.advance(seconds)
    print(f"{case}: {steps / (time.perf_counter() - start) / 1e3:.0f} k agent-steps/s from the sampling's start on",
          flush=True)


def report(data: Path, top: int) -> list[tuple[str, float]]:
    """The ``top`` functions by share of the samples."""
    out = subprocess.run(["perf", "report", "-i", str(data), "--stdio", "--no-children", "--sort", "sym"],
                         capture_output=True, text=True, check=True).stdout
    shares: Counter = Counter()
    for row in out.splitlines():
        match = re.match(r"\s*([\d.]+)%\s+\[\.\]\s+(\S+)", row)
        if match:
            name = match.group(2)
            shares["(unnamed JIT code)" if name.startswith("0x") else name] += float(match.group(1))
    return shares.most_common(top)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=CASES, default="mc2d-qlambda")
    parser.add_argument("--warmup", type=float, default=3.0, help="seconds of the run before sampling")
    parser.add_argument("--seconds", type=float, default=10.0, help="seconds sampled")
    parser.add_argument("--threads", type=int, default=1, help="trial threads (NUMBA_NUM_THREADS)")
    parser.add_argument("--top", type=int, default=12)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.case, args.warmup, args.seconds, Path(args.child))
        return
    for tool in ("perf", "nm"):
        if shutil.which(tool) is None:
            sys.exit(f"profile_run.py needs `{tool}` on PATH (Debian: apt-get install linux-perf binutils)")
    with tempfile.TemporaryDirectory() as tmp:
        ready, data = Path(tmp) / "ready", Path(tmp) / "perf.data"
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"), NUMBA_NUM_THREADS=str(args.threads))
        proc = subprocess.Popen([sys.executable, __file__, "--case", args.case, "--warmup", str(args.warmup),
                                 "--seconds", str(args.seconds + 5), "--child", str(ready)], env=env)
        print(f"compiling {args.case} afresh (a few minutes), then {args.warmup:g} s of warm-up", flush=True)
        while not ready.exists():
            if proc.poll() is not None:
                sys.exit(f"the run stopped before sampling (exit {proc.returncode})")
            time.sleep(0.5)
        subprocess.run(["perf", "record", "-q", "-p", ready.read_text(), "-o", str(data), "--", "sleep",
                        str(args.seconds)], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        rows = report(data, args.top)
        proc.terminate()
        proc.wait()
        perf_map(ready.read_text()).unlink(missing_ok=True)
    print(f"{args.case}, {args.threads} trial thread(s), {args.seconds:g} s sampled (load {os.getloadavg()[0]:.2f}):")
    for name, share in rows:
        print(f"  {share:5.1f}%  {name}")


if __name__ == "__main__":
    main()
