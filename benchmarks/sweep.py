"""Benchmark of adb.sweep: the same grid in-process, on 1 and on 2 local workers.

Prints a markdown table: wall time of the sweep (total, and the compute phase after the
cluster is up), speed-up over 1 worker, the time spent writing the store per run (the
journal entry of every run plus the merges) against the mean run time, and the store
size per run.

    python benchmarks/sweep.py               # the real solver, 16 runs
    python benchmarks/sweep.py --synthetic   # a stand-in burning 0.3 s of CPU per run

Targets (DESIGN.md, issue of the sweep): speed-up >= 1.8 on 2 cores, store overhead
<= 5 % of a run's time.
"""
from __future__ import annotations

import argparse
import functools
import os
import platform
import shutil
import subprocess
import tempfile
import time

GRID = dict(a_a0=[32.42, 64.85], b_a0=[1.0, 3.24, 6.48, 12.97], rate=[0.1, 10.0],
            protocol=["T2"], k=0.1, Sigma0=0.05)


def one(label, runner, scheduler, workers, tmp):
    from adhesion_db.sweep import sweep
    path = os.path.join(tmp, f"{label}.nc")
    states = []
    t0 = time.perf_counter()
    ds = sweep(path, **GRID, runner=runner, scheduler=scheduler, workers=workers,
               progress=states.append)
    total = time.perf_counter() - t0
    last = states[-1]
    n = last.done + last.failed
    assert n == ds.status.size, "every run computed"
    return {"label": label, "n": n, "total": total, "compute": last.elapsed,
            "store_per_run": last.store_seconds / n,
            "run_mean": float(ds.wall_time.mean()),
            "size_per_run": os.path.getsize(path) / n,
            "status": {int(v): int((ds.status == v).sum()) for v in set(ds.status.values.ravel())}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--synthetic", action="store_true",
                    help="a stand-in runner burning 0.3 s CPU per run instead of the solver")
    ap.add_argument("--cpu-seconds", type=float, default=0.3)
    ap.add_argument("--repeat", type=int, default=1,
                    help="interleaved repetitions; the table shows the best of each")
    args = ap.parse_args(argv)
    if args.synthetic:
        from adhesion_db.sweep import synthetic_run
        runner = functools.partial(synthetic_run, cpu_seconds=args.cpu_seconds)
        what = f"stand-in runner (synthetic_run, {args.cpu_seconds} s CPU per run)"
    else:
        runner = "adhesion_db.solver:simulate"
        what = "real solver (adhesion_db.solver.simulate, default graded mesh)"
    configs = [("serial (in-process)", "serial", None), ("1 worker", None, 1),
               ("2 workers", None, 2)]
    best = {}
    loads = []
    for rep in range(args.repeat):      # interleaved repeats, best of each (noisy machines)
        for label, sched, workers in configs:
            tmp = tempfile.mkdtemp(prefix="adb-bench-")
            try:
                r = one(label, runner, sched, workers, tmp)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            loads.append(os.getloadavg()[0])
            if label not in best or r["compute"] < best[label]["compute"]:
                best[label] = r
    rows = [best[c[0]] for c in configs]
    ref = rows[1]
    print(f"# adb.sweep benchmark: {rows[0]['n']} runs, {what}")
    print(f"grid: {GRID}")
    print(f"python {platform.python_version()}, nproc {os.cpu_count()}, best of "
          f"{args.repeat}; 1-min load average after each sweep: "
          + ", ".join(f"{x:.2f}" for x in loads))
    print()
    print("| scheduler | runs | total wall (s) | compute phase (s) | speed-up vs 1 worker "
          "(compute / total) | mean run (s) | store write per run (ms) | store / run time "
          "| store size per run (KiB) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        su = f"{ref['compute'] / r['compute']:.2f} / {ref['total'] / r['total']:.2f}"
        print(f"| {r['label']} | {r['n']} | {r['total']:.2f} | {r['compute']:.2f} | {su} | "
              f"{r['run_mean']:.3f} | {1e3 * r['store_per_run']:.1f} | "
              f"{100 * r['store_per_run'] / r['run_mean']:.1f} % | "
              f"{r['size_per_run'] / 1024:.1f} |")
    try:
        print()
        print("`" + subprocess.run(["date"], capture_output=True, text=True).stdout.strip()
              + "`")
    except OSError:
        pass


if __name__ == "__main__":
    main()
