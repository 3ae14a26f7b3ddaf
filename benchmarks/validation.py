"""Validation of the default numerics on cases outside the certification table.

    python benchmarks/validation.py [--jobs 1] [--out validation.jsonl] [--table-only]
                                    [--cases NAME,...]

The default numerics of solver version 4 blend two quadratures of the interaction
energy with a weight (``Numerics.nodal_weight`` = 2.15) chosen on two cases of the
certification table (r0.1, b300-r0.1), and its error estimate is calibrated on that table.
These cases check both elsewhere: other rates, k = 0.01 and 0.3, the bonded foundation,
other protocols, a/a0 = 100 and 130.  Their references are independent of the blend: the
nodal quadrature (nodal_weight = 1, solver version 3's scheme) on the graded mesh with the
effective element sizes divided by 1, 2 and 4 (3 at a/a0 > 100), every step control divided
by 4, extrapolated with the observed order (benchmarks/convergence.py: ``extrapolate``),
plus the time-step correction (default mesh, dt/16 - dt/4, with the default numerics).
The blend on the mesh/2 dt/4 level is shown as a cross-check of the reference.  The
reference levels are pinned to version 3's mesh (edge 0.16 a0, centre 1.3 a0, uniform fine
zone) and step controls (DT4, DT16 of benchmarks/convergence.py), so that they do not move
with the defaults; the references computed so far are in docs/validation_reference.json.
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
from adhesion_db.physics.greens import MAX_CENTER_A, MAX_EDGE_A, graded_mesh  # noqa: E402
from convergence import (DT4, DT16, FINEST_UNKNOWNS, SIGMA_MAX, extrapolate,  # noqa: E402
                         cost_guess, load, markdown, provenance,
                         run_tasks)

#: the reference sequence is pinned to solver version 3's graded mesh (edge 0.16 a0, centre
#: 1.3 a0, uniform fine zone), whatever the defaults are now
V3_EDGE, V3_CENTER, V3_FINE = 0.16, 1.3, 0.15


def effective_sizes(a_a0):
    """(edge, centre) element sizes of version 3's mesh, after the caps of graded_mesh."""
    he = min(V3_EDGE, MAX_EDGE_A * a_a0)
    return he, max(min(V3_CENTER, MAX_CENTER_A * a_a0), he)


def finest_factor(a_a0):
    he, hc = effective_sizes(a_a0)
    m = graded_mesh(a_a0, he / 4, hc / 4, V3_FINE)
    return 4 if m.half.size <= FINEST_UNKNOWNS else 3


def _case(a_a0, b_a0, rate, protocol="T2", k=0.1, **extra):
    return dict(a_a0=a_a0, b_a0=b_a0, rate=rate, protocol=protocol, k=k, **extra)


VALIDATION = {
    "V-a130-b100-r0.3": _case(129.69, 100.0, 0.3),
    "V-k0.01-r0.3": _case(64.85, 6.48, 0.3, k=0.01),
    "V-bonded-r0.1": _case(64.85, 6.48, 0.1, foundation="bonded", nu=0.3),
    "V-a32-b32-r0.3-k0.3": _case(32.42, 32.42, 0.3, k=0.3),
    "V-a100-b3-r0.03-T4": _case(100.0, 3.0, 0.03, protocol="T4"),
    "V-E0-b2": _case(64.85, 2.0, 1.0, k=1.0),
    "V-a50-b300-r3": _case(50.0, 300.0, 3.0),
    "V-a64-b20-r0.03-T6": _case(64.85, 20.0, 0.03, protocol="T6"),
}


#: certification cases whose reference (docs/convergence_reference.json, solver versions
#: 1-3, no peak refinement) has an error bar above 0.01 %: recomputed here the same way
#: (--recheck), so that the error bar of the default can be judged against them
RECHECK = ["r0.1", "b0.3", "b300-r0.1", "a130-b300-r0.1", "a130-b0.3-r100", "T2-b0.32",
           "T3-b0.32", "T4-b0.32", "T5-b0.32", "T6-b0.32"]


def recheck_cases():
    from convergence import CASES
    return {n: {k: v for k, v in CASES[n].items() if k not in ("uniform", "note")}
            for n in RECHECK}


def levels(case):
    he, hc = effective_sizes(case["a_a0"])
    f = finest_factor(case["a_a0"])
    mesh = lambda g: dict(edge_a0=he / g, center_a0=hc / g, fine_growth=0.0)  # noqa: E731
    nodal = dict(nodal_weight=1.0)
    fixed = dict(step_tol=0.0)          # version 3's fixed step caps
    dt4, dt16 = {**DT4, **fixed}, {**DT16, **fixed}
    return [("default", {}), ("default dt/4", {**mesh(1), **dt4}),
            ("default dt/16", {**mesh(1), **dt16}),
            ("nodal dt/4", {**nodal, **mesh(1), **dt4}),
            ("nodal mesh/2 dt/4", {**nodal, **mesh(2), **dt4}),
            (f"nodal mesh/{f} dt/4", {**nodal, **mesh(f), **dt4}),
            ("mesh/2 dt/4", {**mesh(2), **dt4})]


def run_one(task):
    name, c, label, kw = task
    from adhesion_db.physics.solver import simulate
    t0 = time.perf_counter()
    try:
        ds = simulate(**c, Sigma0=0.05, **kw)
        rec = dict(sigma_po=float(ds.sigma_mean.max()), status=str(ds.status_message.values),
                   error_estimate=float(ds.error_estimate), n_steps=int(ds.n_steps),
                   n_newton=int(ds.n_newton), wall_time=float(ds.wall_time),
                   n_unknowns=int((ds.attrs["n_nodes"] + 1) // 2))
    except Exception as exc:      # a failing run is a result too
        rec = dict(sigma_po=float("nan"), status=f"error: {type(exc).__name__}: {exc}")
    rec["elapsed"] = time.perf_counter() - t0
    return dict(case=name, level=label, kw=kw, **rec)


def analyse(name, res, cases=None):
    c = (cases or VALIDATION)[name]
    f = finest_factor(c["a_a0"])
    get = lambda lab: res.get((name, lab), {}).get("sigma_po", math.nan)  # noqa: E731
    seq = [get("nodal dt/4"), get("nodal mesh/2 dt/4"), get(f"nodal mesh/{f} dt/4")]
    sx, bar, p, how = extrapolate([1.0, 0.5, 1.0 / f], seq, upper=SIGMA_MAX)
    dt_corr = get("default dt/16") - get("default dt/4")
    if not math.isfinite(dt_corr):
        dt_corr = 0.0
    ref = min(sx + dt_corr, SIGMA_MAX)
    d = res.get((name, "default"), {})
    row = dict(case=name, ref=ref, bar_pct=100 * (bar + abs(dt_corr)) / ref, p=p, method=how,
               default=d.get("sigma_po"), err=100 * (d.get("sigma_po", math.nan) / ref - 1),
               est=100 * d.get("error_estimate", math.nan), wall=d.get("wall_time"),
               steps=d.get("n_steps"),
               nodal_err=100 * (seq[0] / ref - 1),
               blend2=100 * (get("mesh/2 dt/4") / ref - 1),
               dt_pct=100 * dt_corr / ref)
    row["ratio"] = row["est"] / abs(row["err"]) if row["err"] else math.inf
    return row


COLS = [("case", "case", ""), ("reference", "ref", ".6f"), ("+- %", "bar_pct", ".3f"),
        ("p", "p", ".2f"), ("method", "method", ""), ("default", "default", ".6f"),
        ("error %", "err", "+.4f"), ("error estimate %", "est", ".4f"),
        ("estimate / |error|", "ratio", ".1f"), ("steps", "steps", ""),
        ("wall s", "wall", ".2f"), ("nodal (v3) dt/4 error %", "nodal_err", "+.3f"),
        ("blend mesh/2 dt/4 error %", "blend2", "+.4f"), ("dt/16 - dt/4 %", "dt_pct", "+.4f")]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="validation.jsonl")
    ap.add_argument("--cases", help="comma-separated case names (default: all)")
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument("--recheck", action="store_true",
                    help="instead: the certification cases of RECHECK (new references)")
    a = ap.parse_args(argv)
    cases = recheck_cases() if a.recheck else VALIDATION
    names = a.cases.split(",") if a.cases else list(cases)
    print(f"# validation: package {provenance()}, {time.strftime('%Y-%m-%d %H:%M')}")
    done = load(a.out)
    if not a.table_only:
        tasks = [(n, cases[n], lab, kw) for n in names for lab, kw in levels(cases[n])
                 if (n, lab) not in done]
        tasks.sort(key=lambda t: -cost_guess(t[1], t[2]))
        run_tasks(tasks, a.out, a.jobs, run_one, done)
    rows = [analyse(n, done, cases) for n in names]
    print(markdown(rows, COLS))


if __name__ == "__main__":
    main()
