"""Certification of the default numerics: sigma_po and its stored error bar against refined
references, and the run time, per case.

    python benchmarks/certify.py [--validation] [--paper] [--cases NAME,...] [--json OUT]

References: the 31 cases of docs/convergence_reference.json (their ``extrapolated`` value:
Richardson on the graded mesh sequence of benchmarks/convergence.py, solver version 3, with
its error bar), replaced by the rechecked references of docs/validation_reference.json
where those exist (``recheck``: the cases whose old references had error bars above
0.01 %); with --validation also the 8 cases of benchmarks/validation.py outside the table.

Per case: the default's sigma_po, its error against the reference, the stored
``error_estimate`` and its ratio to the actual error (target: 1 <= ratio <= 5; where the
error is smaller than the reference's own error bar the actual error is unknown to within
that bar, and the ratio is also given against max(|error|, bar)), the time of a cold run
(builds the layer matrix) and the best of two warm runs, one process, BLAS single-threaded.
With --paper also the paper's uniform M = 200 (its error).  About two minutes.
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import adhesion_db as adb  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
DOCS = os.path.join(HERE, "..", "docs")
sys.path.insert(0, HERE)
from convergence import CASES  # noqa: E402
from validation import VALIDATION  # noqa: E402


def references(validation=False):
    """case -> (kwargs of simulate, reference sigma_po, its error bar in %, source)."""
    old = json.load(open(os.path.join(DOCS, "convergence_reference.json")))
    new = json.load(open(os.path.join(DOCS, "validation_reference.json")))
    out = {}
    for name, r in old.items():
        kw = {k: v for k, v in CASES[name].items() if k not in ("uniform", "note")}
        if name in new:
            out[name] = (kw, new[name]["sigma_po"], new[name]["err_bar_pct"], "recheck")
        else:
            out[name] = (kw, r["extrapolated"], r["extrapolated_err_bar_pct"], "v3")
    if validation:
        for name, c in VALIDATION.items():
            if name in new:
                out[name] = (dict(c), new[name]["sigma_po"], new[name]["err_bar_pct"],
                             "validation")
    return out


def run_case(kw, repeat=2, **extra):
    t0 = time.perf_counter()
    ds = adb.simulate(**kw, **extra)
    cold = time.perf_counter() - t0
    warm = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        ds = adb.simulate(**kw, **extra)
        warm = min(warm, time.perf_counter() - t0)
    po = adb.pulloff(ds)
    return dict(sigma_po=float(po.sigma_po), est=float(ds.error_estimate), cold=cold,
                warm=warm, steps=int(ds.n_steps), newton=int(ds.n_newton),
                status=str(ds.status_message.values), unknowns=(int(ds.attrs["n_nodes"]) + 1) // 2)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--validation", action="store_true", help="also the 8 validation cases")
    ap.add_argument("--paper", action="store_true", help="also the paper's M = 200")
    ap.add_argument("--cases", help="comma-separated case names")
    ap.add_argument("--json", help="write the rows to this JSON file")
    a = ap.parse_args(argv)
    refs = references(a.validation)
    names = a.cases.split(",") if a.cases else list(refs)
    print(f"# {time.strftime('%Y-%m-%d %H:%M')}, {platform.node()}, {os.cpu_count()} cpus, "
          f"load {os.getloadavg()[0]:.1f}, adhesion_db {adb.__version__}, solver "
          f"{adb.Numerics().to_attrs()['solver_version']}")
    head = (f"{'case':20s} {'reference':>9s} {'+-%':>6s} {'default':>9s} {'error %':>8s} "
            f"{'estim. %':>8s} {'est/err':>7s} {'est/max':>7s} {'cold s':>6s} {'warm s':>6s} "
            f"{'steps':>5s}")
    print(head + ("  {:>9s} {:>8s}".format("M=200", "error %") if a.paper else ""))
    rows = []
    for name in names:
        kw, ref, bar, src = refs[name]
        r = run_case(kw)
        err = 100 * (r["sigma_po"] / ref - 1)
        est = 100 * r["est"]
        row = dict(case=name, ref=ref, bar=bar, source=src, err=err, est_pct=est,
                   ratio=est / abs(err) if err else math.inf,
                   ratio_bar=est / max(abs(err), bar) if max(abs(err), bar) > 0 else math.inf,
                   **r)
        line = (f"{name:20s} {ref:9.6f} {bar:6.3f} {r['sigma_po']:9.6f} {err:+8.4f} "
                f"{est:8.4f} {row['ratio']:7.1f} {row['ratio_bar']:7.1f} {r['cold']:6.2f} "
                f"{r['warm']:6.3f} {r['steps']:5d}")
        if a.paper:
            p = run_case(kw, repeat=1, M=200)
            row.update(paper_sigma_po=p["sigma_po"], paper_err=100 * (p["sigma_po"] / ref - 1),
                       paper_warm=p["warm"])
            line += f"  {p['sigma_po']:9.6f} {row['paper_err']:+8.3f}"
        print(line, flush=True)
        rows.append(row)
    worst = max(rows, key=lambda r: abs(r["err"]))
    slow = max(rows, key=lambda r: r["warm"])
    under = [r["case"] for r in rows if r["est_pct"] < abs(r["err"])]
    over = [r["case"] for r in rows if r["est_pct"] > 5 * abs(r["err"])]
    over_bar = [r["case"] for r in rows if r["est_pct"] > 5 * max(abs(r["err"]), r["bar"])]
    print(f"max |error| {abs(worst['err']):.4f} % ({worst['case']}); max warm time "
          f"{slow['warm']:.2f} s ({slow['case']}); over 0.1 %: "
          f"{', '.join(r['case'] for r in rows if abs(r['err']) > 0.1) or 'none'}; over 1 s: "
          f"{', '.join(r['case'] for r in rows if r['warm'] > 1.0) or 'none'}")
    print(f"error estimate below the error: {', '.join(under) or 'none'}")
    print(f"error estimate above 5 x |error|: {len(over)} of {len(rows)}; above 5 x "
          f"max(|error|, reference bar): {', '.join(over_bar) or 'none'}")
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
