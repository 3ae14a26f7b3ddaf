"""Convergence of the pull-off stress sigma_po: the default numerics of ``simulate``
against mesh and time-step refinement, over the range the paper explores.

    python benchmarks/convergence.py [--quick] [--cases NAME,...] [--jobs 2]
                                     [--out results.jsonl] [--table-only] [--no-uniform]

Per case, the pull-off sigma_po = max(sigma_mean) of

* ``default``     : simulate(...) with no numerics arguments (what the issue certifies);
* ``default dt/4``: the default mesh with max_ddelta/4 and max_dH/4 (time-step error);
* ``mesh/2``, ``mesh/4`` (``mesh/3`` on the largest punches, see FINEST_UNKNOWNS): the
  graded mesh with its *effective* edge and centre element sizes divided by 2, 4 (3).
  The effective sizes are min(edge_a0, MAX_EDGE_A a/a0) and min(center_a0,
  MAX_CENTER_A a/a0): on small punches the caps of greens.graded_mesh bind, so dividing
  edge_a0 itself would not refine the mesh at all (a/a0 = 32.42: edge_a0/2 gives the
  default mesh again);
* ``mesh/4 dt/4`` : the finest mesh with the time steps divided by 4;
* optionally (cases with ``uniform=True``) the paper's uniform full-triangle mesh with
  M = 400, 800, 1600, as an independent check of the limit.  That scheme has an
  O(1/M) overhang error (a uniform traction gives sigma_mean = 1 + 1/M), so its
  sequence is extrapolated with its own observed order.

Extrapolated value: with the three graded levels at the default time step, the observed
order p solves (s1 - s2)/(s2 - s3) = (h1^p - h2^p)/(h2^p - h3^p) (h = 1/refinement).  If
the sequence is monotone and 0.7 <= p <= 3 ("consistent with order ~1-2"), Richardson
from the last two levels with that p: s* = s3 + (s3 - s2) h3^p/(h2^p - h3^p), error bar
|s* - s3|; otherwise s* = s3 (the finest) with error bar |s3 - s2|.  The time-step
correction (mesh/4 dt/4 - mesh/4) is added to s* and its size to the error bar.  The
error of the default is sigma_po(default)/s* - 1.

Raw results go to a JSON-lines file (one line per run); a rerun skips the runs already
there, so the study can be interrupted and resumed, and ``--table-only`` just prints the
tables from it.  The package is imported as usual; to pin one version while the package
is being edited, run it from a ``git archive`` snapshot (PYTHONPATH=SNAPSHOT, from a
directory that has no adhesion_db/ in it).  Workers run BLAS single-threaded (OPENBLAS_NUM_THREADS=1) and
parallelise over runs (--jobs, at most 2 on this machine).
"""
from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing as mp  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

from adhesion_db.greens import MAX_CENTER_A, MAX_EDGE_A, graded_mesh  # noqa: E402
from adhesion_db.numerics import Numerics  # noqa: E402

DEF = Numerics()
#: time steps of the "dt/4" levels
DT4 = dict(max_ddelta=DEF.max_ddelta / 4, max_dH=DEF.max_dH / 4)
#: refine by 4 only while the finest mesh has at most this many unknowns (x >= 0
#: nodes); beyond it (a/a0 = 129.69: 1300 unknowns) refine by 3 (975 unknowns)
FINEST_UNKNOWNS = 700
UNIFORM_M = (400, 800, 1600)


def _case(a_a0, b_a0, rate, protocol="T2", k=0.1, uniform=False, note=""):
    return dict(a_a0=a_a0, b_a0=b_a0, rate=rate, protocol=protocol, k=k, uniform=uniform,
                note=note)


A32, A64, A130 = 32.42, 64.85, 129.69
CASES = {
    # viscoelastic k = 0.1, T2: the standard case and its rate series
    "std": _case(A64, 6.48, 10.0, uniform=True, note="standard case"),
    "r0.1": _case(A64, 6.48, 0.1),
    "r1": _case(A64, 6.48, 1.0),
    "r100": _case(A64, 6.48, 100.0),
    # thickness series at r = 10
    "b0.3": _case(A64, 0.3, 10.0),
    "b1": _case(A64, 1.0, 10.0),
    "b3.24": _case(A64, 3.24, 10.0),
    "b32": _case(A64, 32.42, 10.0),
    "b300": _case(A64, 300.0, 10.0),
    "b300-r0.1": _case(A64, 300.0, 0.1, uniform=True, note="thick, slow"),
    # small and large punches, corners of the range
    "a32-b3.24": _case(A32, 3.24, 10.0),
    "a32-b0.3-r0.1": _case(A32, 0.3, 0.1),
    "a32-b300-r100": _case(A32, 300.0, 100.0),
    "a130-b6.48": _case(A130, 6.48, 10.0),
    "a130-b300-r0.1": _case(A130, 300.0, 0.1),
    "a130-b0.3-r100": _case(A130, 0.3, 100.0),
    # elastic limits: E0 (k = 1) and E_inf (k = 1 with a/a0, b/a0 times k = 0.1)
    "E0-b6.48": _case(A64, 6.48, 10.0, k=1.0, uniform=True, note="elastic E0"),
    "E0-b32": _case(A64, 32.42, 10.0, k=1.0, note="elastic E0"),
    "Einf-b6.48": _case(0.1 * A64, 0.648, 10.0, k=1.0, note="elastic E_inf of std"),
    "Einf-b32": _case(0.1 * A64, 3.242, 10.0, k=1.0, note="elastic E_inf of b32"),
}
# the six protocols of Table 1 at rate 10, thin (b/a0 = 0.3242) and standard thickness
for _p in ("T1", "T2", "T3", "T4", "T5", "T6"):
    CASES[f"{_p}-b0.32"] = _case(A64, 0.3242, 10.0, protocol=_p, note="Table 1")
    if _p != "T2":                               # T2 at b/a0 = 6.48 is "std"
        CASES[f"{_p}-b6.48"] = _case(A64, 6.48, 10.0, protocol=_p, note="Table 1")

QUICK = ["std", "b0.3", "a32-b3.24"]


# ----------------------------------------------------------------------------- levels
def effective_sizes(a_a0):
    """(edge, centre) element sizes in units of a0 that graded_mesh really uses."""
    he = min(DEF.edge_a0, MAX_EDGE_A * a_a0)
    hc = max(min(DEF.center_a0, MAX_CENTER_A * a_a0), he)
    return he, hc


def finest_factor(a_a0):
    he, hc = effective_sizes(a_a0)
    m = graded_mesh(a_a0, he / 4, hc / 4, DEF.fine_fraction)
    return 4 if m.half.size <= FINEST_UNKNOWNS else 3


def levels(case, uniform=True):
    """[(label, numerics kwargs)] of a case, cheapest first."""
    a = case["a_a0"]
    he, hc = effective_sizes(a)
    f = finest_factor(a)
    mesh = lambda g: dict(edge_a0=he / g, center_a0=hc / g)  # noqa: E731
    out = [("default", {}), ("default dt/4", dict(DT4)), ("mesh/2", mesh(2)),
           (f"mesh/{f}", mesh(f)), (f"mesh/{f} dt/4", {**mesh(f), **DT4})]
    if uniform and case["uniform"]:
        out += [(f"M={M}", dict(M=M)) for M in UNIFORM_M]
    return out


def cost_guess(case, label):
    """Rough relative cost, to start the longest runs first."""
    f = 1.0
    for tok in label.split():
        if tok.startswith("mesh/"):
            f = float(tok[5:]) ** 3
        elif tok.startswith("M="):
            f = (int(tok[2:]) / 330.0) ** 3
        elif tok == "dt/4":
            f *= 4
    return f * (case["a_a0"] / A64) ** 3 * (5 if case["k"] == 1.0 else 1)


# ----------------------------------------------------------------------------- running
def run_one(task):
    name, label, kw = task
    from adhesion_db.solver import simulate
    c = CASES[name]
    t0 = time.perf_counter()
    try:
        ds = simulate(c["a_a0"], c["b_a0"], c["rate"], protocol=c["protocol"], k=c["k"],
                      Sigma0=0.05, **kw)
        rec = dict(sigma_po=float(ds.sigma_mean.max()),
                   **{k: ds.attrs[k] for k in ("status", "n_steps", "n_newton", "n_rejected",
                                               "n_snaps", "n_nodes", "wall_time")})
        rec["n_unknowns"] = int((ds.attrs["n_nodes"] + 1) // 2)
    except Exception as exc:      # a failing run is a result too
        rec = dict(sigma_po=float("nan"), status=f"error: {type(exc).__name__}: {exc}",
                   wall_time=time.perf_counter() - t0)
    rec["elapsed"] = time.perf_counter() - t0
    return dict(case=name, level=label, kw=kw, **rec)


def load(path):
    out = {}
    if os.path.exists(path):
        with open(path) as fh:
            for line in fh:
                line = line.strip()
                if line:
                    r = json.loads(line)
                    out[(r["case"], r["level"])] = r
    return out


def run_all(names, path, jobs, uniform):
    done = load(path)
    tasks = [(n, lab, kw) for n in names for lab, kw in levels(CASES[n], uniform)
             if (n, lab) not in done]
    tasks.sort(key=lambda t: -cost_guess(CASES[t[0]], t[1]))
    print(f"{len(tasks)} runs to do ({len(done)} already in {path}), {jobs} jobs", flush=True)
    t0 = time.perf_counter()
    with open(path, "a") as fh:
        if jobs > 1:
            pool = mp.get_context("spawn").Pool(jobs, maxtasksperchild=1)
            it = pool.imap_unordered(run_one, tasks)
        else:
            pool, it = None, map(run_one, tasks)
        for i, rec in enumerate(it, 1):
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            done[(rec["case"], rec["level"])] = rec
            print(f"[{i}/{len(tasks)} {time.perf_counter() - t0:7.0f} s] {rec['case']:<16}"
                  f"{rec['level']:<14} sigma_po = {rec['sigma_po']:.6f}  "
                  f"{rec.get('n_unknowns', '-')} unknowns  {rec['elapsed']:.1f} s  "
                  f"{rec['status']}", flush=True)
        if pool is not None:
            pool.close()
            pool.join()
    return done


# ----------------------------------------------------------------------------- analysis
def observed_order(h, s):
    """p with (s1 - s2)/(s2 - s3) = (h1^p - h2^p)/(h2^p - h3^p), or nan."""
    d1, d2 = s[0] - s[1], s[1] - s[2]
    if d1 == 0 or d2 == 0 or d1 * d2 < 0:
        return float("nan")
    q = d1 / d2
    g = lambda p: (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - q  # noqa: E731
    lo, hi = 0.05, 12.0
    if g(lo) * g(hi) > 0:
        return float("nan")
    return brentq(g, lo, hi)


def extrapolate(h, s, p_lo=0.7, p_hi=3.0):
    """(s*, error bar, p, method) from three levels of a sequence (h decreasing)."""
    p = observed_order(h, s)
    if math.isfinite(p) and p_lo <= p <= p_hi:
        r = h[2] ** p / (h[1] ** p - h[2] ** p)
        sx = s[2] + (s[2] - s[1]) * r
        return sx, abs(sx - s[2]), p, "Richardson"
    return s[2], abs(s[2] - s[1]), p, "finest"


def analyse(name, res):
    c = CASES[name]
    f = finest_factor(c["a_a0"])
    get = lambda lab: res.get((name, lab), {}).get("sigma_po", float("nan"))  # noqa: E731
    s0, s0t, s2, sf, sft = (get("default"), get("default dt/4"), get("mesh/2"),
                            get(f"mesh/{f}"), get(f"mesh/{f} dt/4"))
    row = dict(case=name, a_a0=c["a_a0"], b_a0=c["b_a0"], rate=c["rate"], k=c["k"],
               protocol=c["protocol"], default=s0, default_dt4=s0t, mesh2=s2, finest=sf,
               finest_dt4=sft, finest_level=f)
    sx, bar, p, how = extrapolate([1.0, 0.5, 1.0 / f], [s0, s2, sf])
    dt_corr = sft - sf if math.isfinite(sft) else 0.0
    row.update(p=p, method=how, extrapolated=sx + dt_corr, err_bar=bar + abs(dt_corr))
    row["err_default_pct"] = 100 * (s0 / row["extrapolated"] - 1)
    row["err_bar_pct"] = 100 * row["err_bar"] / row["extrapolated"]
    row["dt_err_default_pct"] = 100 * (s0 / s0t - 1)
    row["mesh_err_finest_pct"] = 100 * (sf / (sx) - 1) if math.isfinite(sx) else float("nan")
    uni = [get(f"M={M}") for M in UNIFORM_M]
    row.update({f"M{M}": v for M, v in zip(UNIFORM_M, uni)})
    if all(math.isfinite(v) for v in uni):
        ux, ubar, up, uhow = extrapolate([1 / M for M in UNIFORM_M], uni, 0.5, 3.0)
        row.update(uniform_extrap=ux, uniform_p=up, uniform_method=uhow,
                   uniform_vs_graded_pct=100 * (ux / row["extrapolated"] - 1))
    d = res.get((name, "default"), {})
    row.update(status=d.get("status", "missing"), n_unknowns=d.get("n_unknowns"),
               wall_default=d.get("wall_time"), n_steps=d.get("n_steps"),
               n_snaps=d.get("n_snaps"))
    bad = [lab for (n, lab), r in res.items() if n == name and r.get("status") != "detached"]
    row["not_detached"] = ",".join(bad)
    return row


def fmt(v, spec):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec) if spec else str(v)


def markdown(rows, cols):
    """cols: [(header, key, format spec)] -> a markdown table."""
    head = "| " + " | ".join(h for h, _, _ in cols) + " |"
    sep = "|" + "|".join("---" for _ in cols) + "|"
    body = ["| " + " | ".join(fmt(r.get(k), s) for _, k, s in cols) + " |" for r in rows]
    return "\n".join([head, sep] + body)


MAIN_COLS = [("case", "case", ""), ("a/a0", "a_a0", ".4g"), ("b/a0", "b_a0", ".4g"),
             ("r", "rate", "g"), ("k", "k", "g"), ("prot", "protocol", ""),
             ("default", "default", ".5f"), ("dflt dt/4", "default_dt4", ".5f"),
             ("mesh/2", "mesh2", ".5f"), ("mesh/f", "finest", ".5f"), ("f", "finest_level", "d"),
             ("mesh/f dt/4", "finest_dt4", ".5f"), ("p", "p", ".2f"), ("method", "method", ""),
             ("extrapolated", "extrapolated", ".5f"), ("+-", "err_bar_pct", ".3f"),
             ("err default %", "err_default_pct", "+.3f"),
             ("dt err dflt %", "dt_err_default_pct", "+.3f")]
EXTRA_COLS = [("case", "case", ""), ("unknowns", "n_unknowns", ""),
              ("steps", "n_steps", ""), ("snaps", "n_snaps", ""),
              ("wall dflt s", "wall_default", ".2f"), ("status", "status", ""),
              ("runs not detached", "not_detached", "")]
UNI_COLS = [("case", "case", ""), ("M=400", "M400", ".5f"), ("M=800", "M800", ".5f"),
            ("M=1600", "M1600", ".5f"), ("p", "uniform_p", ".2f"),
            ("method", "uniform_method", ""), ("uniform extrap.", "uniform_extrap", ".5f"),
            ("graded extrap.", "extrapolated", ".5f"),
            ("uniform vs graded %", "uniform_vs_graded_pct", "+.3f")]


def report(names, res):
    rows = [analyse(n, res) for n in names]
    print("\n## sigma_po per refinement level (f: finest refinement factor)\n")
    print(markdown(rows, MAIN_COLS))
    print("\n## default runs\n")
    print(markdown(rows, EXTRA_COLS))
    urows = [r for r in rows if "uniform_extrap" in r]
    if urows:
        print("\n## uniform full-triangle meshes (the paper's scheme), independent check\n")
        print(markdown(urows, UNI_COLS))
    errs = [(abs(r["err_default_pct"]), r["case"]) for r in rows
            if math.isfinite(r["err_default_pct"])]
    if errs:
        e, c = max(errs)
        over = [f"{cc} ({ee:.3f} %)" for ee, cc in sorted(errs, reverse=True) if ee > 0.5]
        print(f"\nmax |error| of the default: {e:.3f} % ({c}); "
              f"cases over 0.5 %: {', '.join(over) if over else 'none'}")
    return rows


def provenance():
    """Where adhesion_db is imported from, and its git commit (or a COMMIT file next to
    it, for a snapshot made with ``git archive``)."""
    import subprocess

    import adhesion_db
    root = os.path.dirname(os.path.dirname(os.path.abspath(adhesion_db.__file__)))
    try:
        commit = subprocess.run(["git", "-C", root, "describe", "--always", "--dirty"],
                                capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        f = os.path.join(root, "COMMIT")
        commit = open(f).read().strip() if os.path.exists(f) else "unknown"
    return f"adhesion_db {adhesion_db.__version__} from {root}, commit {commit}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    ap.add_argument("--cases", help="comma-separated case names (default: all)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="convergence_results.jsonl",
                    help="JSON-lines file of the runs (resumed if it exists)")
    ap.add_argument("--no-uniform", action="store_true", help="skip the uniform M sequence")
    ap.add_argument("--table-only", action="store_true", help="no runs, tables from --out")
    ap.add_argument("--list", action="store_true", help="list the cases and their levels")
    a = ap.parse_args(argv)
    names = QUICK if a.quick else (a.cases.split(",") if a.cases else list(CASES))
    unknown = [n for n in names if n not in CASES]
    if unknown:
        ap.error(f"unknown case(s) {unknown}; known: {', '.join(CASES)}")
    if a.list:
        for n in names:
            print(n, CASES[n], [lab for lab, _ in levels(CASES[n], not a.no_uniform)])
        return
    print(f"# convergence of sigma_po: {platform.node()}, {os.cpu_count()} cpus, "
          f"python {sys.version.split()[0]}, numpy {np.__version__}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}")
    print(f"# default numerics: {json.dumps(DEF.to_dict(), sort_keys=True)}")
    print(f"# package: {provenance()}")
    res = load(a.out) if a.table_only else run_all(names, a.out, a.jobs, not a.no_uniform)
    report(names, res)


if __name__ == "__main__":
    main()
