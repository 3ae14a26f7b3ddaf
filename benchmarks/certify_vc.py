"""Certification of the crack speed V_c at pull-off: the default numerics against refined runs.

    python benchmarks/certify_vc.py [--cases NAME,...] [--jobs N] [--out FILE.jsonl]
                                    [--table-only]

For every case of benchmarks/convergence.py (and the validation cases of
benchmarks/validation.py) where the crack moves at pull-off (the default run is not a
uniform detachment), V_c of ``adb.pulloff`` (its default estimator, and the line and
parabola fits, ``degree`` 1 and 2) from the default numerics and from the levels
mesh/2 dt/4 and mesh/f dt/4 (f = 4, 3 at a/a0 = 129.69: the finest levels of
convergence.py).  The reference is the finest level; the change between the two refined
levels is its uncertainty.  Target (issue 12): the default within 2 % where the crack
moves.  Results are appended to ``--out`` (one JSON line per run), so an interrupted run
resumes.
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from convergence import (CASES, DT4, cost_guess, effective_sizes, finest_factor,  # noqa: E402
                         provenance, run_tasks)
from validation import VALIDATION  # noqa: E402

#: V_c estimators of adb.pulloff compared here
DEGREES = {"auto": None, "line": 1, "parabola": 2}
#: V_c counts as defined at pull-off where the default's own fit error (V_c_err) is below
#: FIT_MAX and the two refined levels agree within REF_MAX (else the crack hardly moves,
#: or jumps from node to node: thin layers near uniform detachment, elastic layers)
FIT_MAX, REF_MAX = 0.05, 0.02
TARGET = 0.02


def all_cases():
    out = {n: {k: v for k, v in c.items() if k not in ("uniform", "note")}
           for n, c in CASES.items()}
    out.update({n: dict(c) for n, c in VALIDATION.items()})
    return out


def levels(case):
    he, hc = effective_sizes(case["a_a0"])
    f = finest_factor(case["a_a0"])
    mesh = lambda g: dict(edge_a0=he / g, center_a0=hc / g)  # noqa: E731
    return [("default", {}), ("mesh/2 dt/4", {**mesh(2), **DT4}),
            (f"mesh/{f} dt/4", {**mesh(f), **DT4})]


def run_one(task):
    import adhesion_db as adb
    name, case, label, kw = task
    t0 = time.perf_counter()
    ds = adb.simulate(**case, **kw)
    rec = {"case": name, "level": label, "wall": time.perf_counter() - t0,
           "sigma_po": float(ds.sigma_mean.max()), "status": str(ds.status_message.values)}
    for est, deg in DEGREES.items():
        po = adb.pulloff(ds, degree=deg)
        rec[f"V_c_{est}"] = float(po.V_c)
        rec[f"V_c_err_{est}"] = float(po.V_c_err)
        rec["uniform"] = int(po.uniform_detachment)
    rec["elapsed"] = time.perf_counter() - t0
    return rec


def load(path):
    done = {}
    if os.path.exists(path):
        for line in open(path):
            r = json.loads(line)
            done[(r["case"], r["level"])] = r
    return done


def run_all(names, path, jobs):
    cases = all_cases()
    done = load(path)
    # the default first: only cases whose crack moves get refined runs
    todo = [(n, cases[n], "default", {}) for n in names if (n, "default") not in done]
    run_tasks(todo, path, jobs, run_one, done)
    moving = [n for n in names if not done[(n, "default")]["uniform"]]
    todo = [(n, cases[n], lab, kw) for n in moving for lab, kw in levels(cases[n])[1:]
            if (n, lab) not in done]
    todo.sort(key=lambda t: -cost_guess(t[1], t[2]))
    return run_tasks(todo, path, jobs, run_one, done)


def report(names, done):
    cases = all_cases()
    print(f"| case | V_c ref | ref +- % | " + " | ".join(f"error {e} %" for e in DEGREES)
          + " | fit error % | V_c defined |")
    print("|---|---|---|" + "---|" * len(DEGREES) + "---|---|")
    worst = {e: (0.0, "") for e in DEGREES}
    n_def = n_ok = 0
    for n in names:
        d = done.get((n, "default"))
        if d is None or d["uniform"]:
            continue
        labs = [lab for lab, _ in levels(cases[n])]
        fine, mid = done.get((n, labs[2])), done.get((n, labs[1]))
        if fine is None or mid is None:
            continue
        ref = fine["V_c_auto"]
        bar = abs(mid["V_c_auto"] / ref - 1)
        errs = {e: d[f"V_c_{e}"] / fine[f"V_c_{e}"] - 1 for e in DEGREES}
        fit = abs(d["V_c_err_auto"] / d["V_c_auto"])
        defined = fit < FIT_MAX and bar < REF_MAX
        if defined:
            n_def += 1
            n_ok += abs(errs["auto"]) <= TARGET
            for e, v in errs.items():
                if math.isfinite(v):
                    worst[e] = max(worst[e], (100 * abs(v), n))
        print(f"| {n} | {ref:.4g} | {100 * bar:.2f} | "
              + " | ".join(f"{100 * errs[e]:+.2f}" for e in DEGREES)
              + f" | {100 * fit:.2f} | {'yes' if defined else 'no'} |")
    print()
    print(f"V_c defined (fit error < {100 * FIT_MAX:.0f} %, refined levels within "
          f"{100 * REF_MAX:.0f} %) on {n_def} cases; the default's V_c (auto) within "
          f"{100 * TARGET:.0f} % on {n_ok} of them")
    for e, (v, n) in worst.items():
        print(f"worst |error| of V_c ({e}, against itself on the finest level) where "
              f"defined: {v:.2f} % ({n})")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", help="comma-separated case names")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="certify_vc.jsonl")
    ap.add_argument("--table-only", action="store_true")
    a = ap.parse_args(argv)
    names = a.cases.split(",") if a.cases else list(all_cases())
    print(f"# {time.strftime('%Y-%m-%d %H:%M')}, {os.cpu_count()} cpus, "
          f"load {os.getloadavg()[0]:.2f}; {provenance()}")
    done = load(a.out) if a.table_only else run_all(names, a.out, a.jobs)
    report(names, done)


if __name__ == "__main__":
    main()
