"""Convergence of the pull-off stress sigma_po: the default numerics of ``simulate``
against mesh and time-step refinement, over the range the paper explores.

    python benchmarks/convergence.py [--quick] [--cases NAME,...] [--jobs 2]
                                     [--out results.jsonl] [--table-only] [--no-uniform]
                                     [--variant 'fine_fraction=0.25' ...]

Per case, the pull-off sigma_po = max(sigma_mean) of

* ``default``      : simulate(...) with no numerics arguments (what the issue certifies);
* ``mesh/2``, ``mesh/4`` (``mesh/3`` on the largest punches, see FINEST_UNKNOWNS): the
  graded mesh with its *effective* edge and centre element sizes divided by 2, 4 (3).
  The effective sizes are min(edge_a0, MAX_EDGE_A a/a0) and min(center_a0,
  MAX_CENTER_A a/a0): on small punches the caps of greens.graded_mesh bind, so dividing
  edge_a0 itself would not refine the mesh at all (a/a0 = 32.42: edge_a0/2 gives the
  default mesh again);
* ``... dt/4``     : the same meshes with every step control (max_ddelta, max_dH,
  max_dac_a0) divided by 4; ``default dt/16``: the default mesh with them divided by 16;
* optionally (cases with ``uniform=True``) the paper's uniform full-triangle mesh with
  M = 400, 800, 1600 (default step controls), as an independent check of the limit.
  That scheme has an O(1/M) overhang error (a uniform traction gives sigma_mean =
  1 + 1/M), so its sequence is extrapolated with its own observed order;
* ``var SPEC``     : variants of the default numerics (--variant), to find a setting
  that fixes a case that misses the target, and its cost.

Extrapolated value: the mesh sequence at the refined time step (default dt/4, mesh/2
dt/4, mesh/f dt/4) gives the observed order p from (s1 - s2)/(s2 - s3) = (h1^p - h2^p)/
(h2^p - h3^p) (h = 1/refinement).  If the sequence is monotone, 0.7 <= p <= 3
("consistent with order ~1-2") and the result is <= 1 (sigma_mean cannot exceed the
peak LJ traction), Richardson from the last two levels with that p: s* = s3 + (s3 - s2)
h3^p/(h2^p - h3^p), error bar |s* - s3|; otherwise s* = s3 (the finest) with error bar
|s3 - s2|.  The remaining time-step error, (default dt/16) - (default dt/4), is added to
s* and its size to the error bar, and s* is capped at 1.  The error of the default is
sigma_po(default)/s* - 1, split into its mesh part (default dt/4 against the mesh limit)
and its time-step part (default against default dt/16).

``--scan``: thin layers detach uniformly (cohesive regime), and the peak of sigma_mean is
then the smooth, sharp maximum of the LJ law: its sampled maximum depends on where the
steps happen to fall, so a few cases cannot bound the error.  The scan runs 143 such
cases (a/a0 x b/a0 <= 1 x 13 rates, T2; T4 and T6) with the default, the variants, and
the default mesh at dt/16 as the reference.

Raw results go to a JSON-lines file (one line per run); a rerun skips the runs already
there, so the study can be interrupted and resumed, and ``--table-only`` just prints the
tables from it.  The package is imported as usual; to pin one version while the package
is being edited, run it from a ``git archive`` snapshot (PYTHONPATH=SNAPSHOT, from a
directory that has no adhesion_db/ in it).  Workers run BLAS single-threaded
(OPENBLAS_NUM_THREADS=1) and parallelise over runs (--jobs, at most 2 on this machine).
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

from adhesion_db.physics.greens import MAX_CENTER_A, MAX_EDGE_A, graded_mesh  # noqa: E402
from adhesion_db.physics.numerics import Numerics  # noqa: E402

DEF = Numerics()
#: time steps of the "dt/4" levels
DT4 = dict(max_ddelta=DEF.max_ddelta / 4, max_dH=DEF.max_dH / 4,
           max_dac_a0=DEF.max_dac_a0 / 4, step_tol=DEF.step_tol / 16)
DT16 = {**{k: v / (16 if k == "step_tol" else 4) for k, v in DT4.items()},
        "max_steps": 1_000_000}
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
    m = graded_mesh(a_a0, he / 4, hc / 4, DEF.fine_fraction, DEF.fine_growth)
    return 4 if m.half.size <= FINEST_UNKNOWNS else 3


def parse_variant(spec):
    """"edge_a0=0.08,fine_fraction=0.25" -> numerics kwargs (floats)."""
    out = {}
    for item in spec.split(","):
        key, val = item.split("=")
        key = key.strip()
        if key not in DEF.to_dict():
            raise ValueError(f"unknown numerics field {key!r} in variant {spec!r}")
        out[key] = float(val)
    return out


def levels(case, uniform=True, variants=()):
    """[(label, numerics kwargs)] of a case."""
    a = case["a_a0"]
    he, hc = effective_sizes(a)
    f = finest_factor(a)
    mesh = lambda g: dict(edge_a0=he / g, center_a0=hc / g)  # noqa: E731
    out = [("default", {}), ("default dt/4", dict(DT4)), ("default dt/16", dict(DT16)),
           ("mesh/2", mesh(2)), ("mesh/2 dt/4", {**mesh(2), **DT4}),
           (f"mesh/{f}", mesh(f)), (f"mesh/{f} dt/4", {**mesh(f), **DT4})]
    if uniform and case["uniform"]:
        out += [(f"M={M}", dict(M=M)) for M in UNIFORM_M]
    out += [(f"var {v}", parse_variant(v)) for v in variants]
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
        elif tok == "dt/16":
            f *= 16
    return f * (case["a_a0"] / A64) ** 3 * (5 if case["k"] == 1.0 else 1)


# ----------------------------------------------------------------------------- running
def run_one(task):
    name, c, label, kw = task
    from adhesion_db.physics.solver import simulate
    t0 = time.perf_counter()
    try:
        ds = simulate(c["a_a0"], c["b_a0"], c["rate"], protocol=c["protocol"], k=c["k"],
                      Sigma0=0.05, **kw)
        rec = dict(sigma_po=float(ds.sigma_mean.max()), status=str(ds.status_message.values),
                   error_estimate=float(ds.error_estimate),
                   **{k: int(ds[k]) for k in ("n_steps", "n_newton")},
                   wall_time=float(ds.wall_time),
                   **{k: int(ds.attrs[k]) for k in ("n_rejected", "n_snaps", "n_nodes")})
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


def run_tasks(tasks, path, jobs, run, done):
    """Run ``tasks`` (case, case dict, level label, kwargs) with ``run`` (a module-level
    function, for the spawn pool) on ``jobs`` processes, appending one JSON line per run to
    ``path`` (so an interrupted study resumes) and adding it to ``done``."""
    print(f"{len(tasks)} runs to do ({len(done)} already in {path}), {jobs} jobs", flush=True)
    t0 = time.perf_counter()
    with open(path, "a") as fh:
        if jobs > 1:
            pool = mp.get_context("spawn").Pool(jobs, maxtasksperchild=1)
            it = pool.imap_unordered(run, tasks)
        else:
            pool, it = None, map(run, tasks)
        for i, rec in enumerate(it, 1):
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            done[(rec["case"], rec["level"])] = rec
            print(f"[{i}/{len(tasks)} {time.perf_counter() - t0:7.0f} s] {rec['case']:<22}"
                  f"{rec['level']:<20} sigma_po = {rec['sigma_po']:.6f}  "
                  f"{rec.get('n_unknowns', '-')} unknowns  {rec.get('n_steps', '-')} steps  "
                  f"{rec['elapsed']:.1f} s  {rec['status']}", flush=True)
        if pool is not None:
            pool.close()
            pool.join()
    return done


def run_all(names, path, jobs, uniform, variants=(), cases=None, level_fn=None):
    cases = CASES if cases is None else cases
    level_fn = levels if level_fn is None else level_fn
    done = load(path)
    tasks = [(n, cases[n], lab, kw) for n in names
             for lab, kw in level_fn(cases[n], uniform, variants) if (n, lab) not in done]
    tasks.sort(key=lambda t: -cost_guess(t[1], t[2]))
    return run_tasks(tasks, path, jobs, run_one, done)


# ----------------------------------------------------------------------------- analysis
def observed_order(h, s):
    """p with (s1 - s2)/(s2 - s3) = (h1^p - h2^p)/(h2^p - h3^p), or nan."""
    if not all(math.isfinite(v) for v in s):
        return float("nan")
    d1, d2 = s[0] - s[1], s[1] - s[2]
    if d1 == 0 or d2 == 0 or d1 * d2 < 0:
        return float("nan")
    q = d1 / d2
    g = lambda p: (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - q  # noqa: E731
    lo, hi = 0.05, 12.0
    if g(lo) * g(hi) > 0:
        return float("nan")
    return brentq(g, lo, hi)


def extrapolate(h, s, p_lo=0.7, p_hi=3.0, upper=math.inf):
    """(s*, error bar, p, method) from three levels of a sequence (h decreasing).

    Richardson with the observed order if the sequence is monotone, the order is in
    [p_lo, p_hi] and s* stays below ``upper`` (a physical bound); else the finest level
    with its last change as the error bar."""
    p = observed_order(h, s)
    if math.isfinite(p) and p_lo <= p <= p_hi:
        r = h[2] ** p / (h[1] ** p - h[2] ** p)
        sx = s[2] + (s[2] - s[1]) * r
        if sx <= upper:
            return sx, abs(sx - s[2]), p, "Richardson"
    return s[2], abs(s[2] - s[1]), p, "finest"


#: sigma_mean <= 1 on a graded mesh (half hats at the edges, |traction| <= sigma0)
SIGMA_MAX = 1.0


def reference_row(name, c, res):
    """(row, f, get): the levels of case ``name`` (``c`` its parameters) found in ``res``,
    and its reference: Richardson on the graded sequence at the refined time step (default
    dt/4, mesh/2 dt/4, mesh/f dt/4), plus the dt/4 -> dt/16 change of the default mesh
    (as a correction and in the error bar), capped at SIGMA_MAX; the default's errors
    against it, split into time step (against dt/16) and mesh (dt/4).  ``get(label)`` is
    sigma_po of a level."""
    f = finest_factor(c["a_a0"])
    get = lambda lab: res.get((name, lab), {}).get("sigma_po", float("nan"))  # noqa: E731
    row = dict(case=name, a_a0=c["a_a0"], b_a0=c["b_a0"], rate=c["rate"], k=c["k"],
               protocol=c["protocol"], finest_level=f,
               default=get("default"), default_dt4=get("default dt/4"),
               default_dt16=get("default dt/16"), mesh2=get("mesh/2"),
               mesh2_dt4=get("mesh/2 dt/4"), finest=get(f"mesh/{f}"),
               finest_dt4=get(f"mesh/{f} dt/4"))
    h = [1.0, 0.5, 1.0 / f]
    sx, bar, p, how = extrapolate(h, [row["default_dt4"], row["mesh2_dt4"], row["finest_dt4"]],
                                  upper=SIGMA_MAX)
    dt_corr = row["default_dt16"] - row["default_dt4"]
    if not math.isfinite(dt_corr):
        dt_corr = 0.0
    ref = sx + dt_corr
    if ref > SIGMA_MAX:       # the dt correction of a noisy (thin-layer) case overshoots
        ref, how = SIGMA_MAX, how + ", capped at 1"
    row.update(p=p, method=how, extrapolated=ref, err_bar=bar + abs(dt_corr), dt_corr=dt_corr)
    row["err_bar_pct"] = 100 * row["err_bar"] / ref
    row["err_default_pct"] = 100 * (row["default"] / ref - 1)
    row["dt_err_default_pct"] = 100 * (row["default"] / row["default_dt16"] - 1)
    row["mesh_err_default_pct"] = 100 * (row["default_dt4"] / sx - 1)
    # the same order fitted to the default-time-step sequence (for the table only)
    row["p_dflt_dt"] = observed_order(h, [row["default"], row["mesh2"], row["finest"]])
    return row, f, get


def analyse(name, res, variants=()):
    """The reference of a case and the errors of the default (and of the variants).

    Mesh: Richardson on the graded sequence at the refined time step (default dt/4,
    mesh/2 dt/4, mesh/f dt/4).  Time step: the change from dt/4 to dt/16 on the default
    mesh is added (as a correction and to the error bar).  The default-time-step mesh
    sequence (default, mesh/2, mesh/f) is shown too."""
    c = CASES[name]
    row, f, get = reference_row(name, c, res)
    row["dt_corr_pct"] = 100 * row.pop("dt_corr") / row["extrapolated"]
    ref = row["extrapolated"]
    uni = [get(f"M={M}") for M in UNIFORM_M]
    row.update({f"M{M}": v for M, v in zip(UNIFORM_M, uni)})
    if all(math.isfinite(v) for v in uni):
        ux, ubar, up, uhow = extrapolate([1 / M for M in UNIFORM_M], uni, 0.5, 3.0)
        row.update(uniform_extrap=ux, uniform_p=up, uniform_method=uhow,
                   uniform_vs_graded_pct=100 * (ux / ref - 1),
                   M1600_err_pct=100 * (uni[-1] / ref - 1))
    d = res.get((name, "default"), {})
    row.update(status=d.get("status", "missing"), n_unknowns=d.get("n_unknowns"),
               wall_default=d.get("wall_time"), n_steps=d.get("n_steps"),
               n_newton=d.get("n_newton"), n_snaps=d.get("n_snaps"))
    fl = res.get((name, f"mesh/{f} dt/4"), {})
    row.update(n_unknowns_finest=fl.get("n_unknowns"), wall_finest=fl.get("wall_time"))
    for v in variants:
        r = res.get((name, f"var {v}"), {})
        row[f"var {v}"] = 100 * (r.get("sigma_po", float("nan")) / ref - 1)
        row[f"var {v} steps"] = r.get("n_steps")
        row[f"var {v} wall"] = r.get("wall_time")
        row[f"var {v} unknowns"] = r.get("n_unknowns")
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
             ("default", "default", ".5f"), ("mesh/2", "mesh2", ".5f"),
             ("mesh/f", "finest", ".5f"), ("f", "finest_level", "d"),
             ("dflt dt/4", "default_dt4", ".5f"), ("dflt dt/16", "default_dt16", ".5f"),
             ("mesh/2 dt/4", "mesh2_dt4", ".5f"), ("mesh/f dt/4", "finest_dt4", ".5f"),
             ("p", "p", ".2f"), ("method", "method", ""),
             ("extrapolated", "extrapolated", ".5f"), ("+- %", "err_bar_pct", ".3f"),
             ("err default %", "err_default_pct", "+.3f"),
             ("of it: mesh %", "mesh_err_default_pct", "+.3f"),
             ("time step %", "dt_err_default_pct", "+.3f")]
EXTRA_COLS = [("case", "case", ""), ("unknowns", "n_unknowns", ""),
              ("steps", "n_steps", ""), ("Newton", "n_newton", ""), ("snaps", "n_snaps", ""),
              ("wall dflt s", "wall_default", ".2f"), ("status", "status", ""),
              ("finest unknowns", "n_unknowns_finest", ""),
              ("wall finest dt/4 s", "wall_finest", ".0f"),
              ("runs not detached", "not_detached", "")]
UNI_COLS = [("case", "case", ""), ("M=400", "M400", ".5f"), ("M=800", "M800", ".5f"),
            ("M=1600", "M1600", ".5f"), ("M=1600 err %", "M1600_err_pct", "+.3f"),
            ("p", "uniform_p", ".2f"), ("method", "uniform_method", ""),
            ("uniform extrap.", "uniform_extrap", ".5f"),
            ("graded extrap.", "extrapolated", ".5f"),
            ("uniform vs graded %", "uniform_vs_graded_pct", "+.3f")]


def report(names, res, variants=()):
    rows = [analyse(n, res, variants) for n in names]
    print("\n## sigma_po per refinement level (f: finest refinement factor)\n")
    print(markdown(rows, MAIN_COLS))
    print("\n## default runs (wall times on a shared machine: indicative)\n")
    print(markdown(rows, EXTRA_COLS))
    urows = [r for r in rows if "uniform_extrap" in r]
    if urows:
        print("\n## uniform full-triangle meshes (the paper's scheme), independent check\n")
        print(markdown(urows, UNI_COLS))
    if variants:
        print("\n## variants of the default (error % against the extrapolated value; "
              "steps of the run)\n")
        cols = [("case", "case", ""), ("default", "err_default_pct", "+.3f"),
                ("steps", "n_steps", "")]
        for v in variants:
            cols += [(v, f"var {v}", "+.3f"), ("steps", f"var {v} steps", "")]
        print(markdown(rows, cols))
        summ = []
        for v in variants + ("",):
            key = f"var {v}" if v else "err_default_pct"
            e = [abs(r[key]) for r in rows if math.isfinite(r.get(key, math.nan))]
            st = [r[f"var {v} steps" if v else "n_steps"] or 0 for r in rows]
            st0 = [r["n_steps"] or 0 for r in rows]
            un = [r.get(f"var {v} unknowns" if v else "n_unknowns") or 0 for r in rows]
            wl = [r.get(f"var {v} wall" if v else "wall_default") or 0 for r in rows]
            if e:
                summ.append(dict(variant=v or "(default)", max_err=max(e),
                                 n_over=sum(x > 0.5 for x in e), steps=sum(st) / max(sum(st0), 1),
                                 unknowns=max(un), wall=sum(wl)))
        print()
        print(markdown(summ, [("variant", "variant", ""), ("max abs err %", "max_err", ".3f"),
                              ("cases over 0.5 %", "n_over", "d"),
                              ("steps / default", "steps", ".2f"),
                              ("max unknowns", "unknowns", ""),
                              ("sum of wall s (indicative)", "wall", ".1f")]))
    errs = [(abs(r["err_default_pct"]), r["case"]) for r in rows
            if math.isfinite(r["err_default_pct"])]
    if errs:
        e, c = max(errs)
        over = [f"{cc} ({ee:.3f} %)" for ee, cc in sorted(errs, reverse=True) if ee > 0.5]
        print(f"\nmax |error| of the default: {e:.3f} % ({c}); "
              f"cases over 0.5 %: {', '.join(over) if over else 'none'}")
    return rows


# ----------------------------------------------------------------------------- scan
#: thin layers (near-cohesive, uniform detachment): the peak of sigma_mean is smooth and
#: sharp (the LJ maximum), so its sampled maximum depends on where the steps fall
SCAN_A = (A32, A64, A130)
SCAN_B = (0.3, 0.5, 1.0)
SCAN_RATES = tuple(float(f"{r:.4g}") for r in np.logspace(-1, 2, 13))


def scan_cases():
    out = {}
    for a in SCAN_A:
        for b in SCAN_B:
            for r in SCAN_RATES:
                out[f"scan-a{a:g}-b{b:g}-r{r:g}-T2"] = _case(a, b, r)
    for prot in ("T4", "T6"):
        for r in SCAN_RATES:
            out[f"scan-a{A64:g}-b0.3242-r{r:g}-{prot}"] = _case(A64, 0.3242, r, protocol=prot)
    return out


def scan_levels(case, uniform=False, variants=()):
    return ([("default", {}), ("default dt/16", dict(DT16))]
            + [(f"var {v}", parse_variant(v)) for v in variants])


def scan_report(cases, res, variants):
    """Errors against the default mesh at dt/16 (capped at sigma_mean = 1)."""
    rows = []
    for n, c in cases.items():
        ref = res.get((n, "default dt/16"), {}).get("sigma_po", math.nan)
        ref = min(ref, SIGMA_MAX)
        row = dict(case=n, ref=ref)
        for lab in ["default"] + [f"var {v}" for v in variants]:
            r = res.get((n, lab), {})
            row[lab] = 100 * (r.get("sigma_po", math.nan) / ref - 1)
            row[lab + " steps"] = r.get("n_steps")
            row[lab + " wall"] = r.get("wall_time")
        rows.append(row)
    summ = []
    for lab in ["default"] + [f"var {v}" for v in variants]:
        e = np.array([abs(r[lab]) for r in rows if math.isfinite(r[lab])])
        if e.size == 0:
            continue
        worst = max(rows, key=lambda r: abs(r[lab]) if math.isfinite(r[lab]) else -1)
        st = sum(r[lab + " steps"] or 0 for r in rows) / max(
            sum(r["default steps"] or 0 for r in rows), 1)
        summ.append(dict(level=lab, n=e.size, max=e.max(), worst=worst["case"],
                         p95=float(np.percentile(e, 95)), median=float(np.median(e)),
                         over05=int((e > 0.5).sum()), over01=int((e > 0.1).sum()),
                         steps=st, wall=sum(r[lab + " wall"] or 0 for r in rows)))
    print(f"\n## thin-layer scan: {len(rows)} cases (a/a0 {SCAN_A}, b/a0 {SCAN_B}, "
          f"13 rates 0.1-100, T2; T4, T6 at b/a0 = 0.3242), |error| % against the default "
          f"mesh at dt/16\n")
    print(markdown(summ, [("numerics", "level", ""), ("runs", "n", "d"),
                          ("max |err| %", "max", ".3f"), ("worst case", "worst", ""),
                          ("95th pct %", "p95", ".3f"), ("median %", "median", ".3f"),
                          ("> 0.5 %", "over05", "d"), ("> 0.1 %", "over01", "d"),
                          ("steps / default", "steps", ".2f"),
                          ("sum of wall s", "wall", ".0f")]))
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
    ap.add_argument("--variant", action="append", default=[],
                    help="a variant of the default numerics, e.g. 'fine_fraction=0.25' or "
                         "'edge_a0=0.08,max_dH=0.025', run on every case (repeatable)")
    ap.add_argument("--scan", action="store_true",
                    help="instead of the cases: the thin-layer peak-sampling scan (default, "
                         "the variants, and the default mesh at dt/16 as reference)")
    a = ap.parse_args(argv)
    if a.scan:
        cases = scan_cases()
        names = list(cases)
        print(f"# thin-layer scan, package: {provenance()}")
        res = load(a.out) if a.table_only else run_all(
            names, a.out, a.jobs, False, a.variant, cases=cases, level_fn=scan_levels)
        scan_report(cases, res, tuple(a.variant))
        return
    names = QUICK if a.quick else (a.cases.split(",") if a.cases else list(CASES))
    unknown = [n for n in names if n not in CASES]
    if unknown:
        ap.error(f"unknown case(s) {unknown}; known: {', '.join(CASES)}")
    if a.list:
        for n in names:
            print(n, CASES[n], [lab for lab, _ in levels(CASES[n], not a.no_uniform, a.variant)])
        return
    print(f"# convergence of sigma_po: {platform.node()}, {os.cpu_count()} cpus, "
          f"python {sys.version.split()[0]}, numpy {np.__version__}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}")
    print(f"# default numerics: {json.dumps(DEF.to_dict(), sort_keys=True)}")
    print(f"# package: {provenance()}")
    res = load(a.out) if a.table_only else run_all(names, a.out, a.jobs, not a.no_uniform,
                                                   a.variant)
    report(names, res, tuple(a.variant))


if __name__ == "__main__":
    main()
