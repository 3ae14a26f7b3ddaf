"""Certification of the default numerics of the circular (axisymmetric) flat punch.

    python benchmarks/certify_axisymmetric.py [--quick] [--refs docs/axisymmetric_reference.json]
    python benchmarks/certify_axisymmetric.py --study [--quick] [--cases A,B] [--jobs 2]
                                              [--out axi_conv.jsonl] [--table-only] [--write-refs]
    python benchmarks/certify_axisymmetric.py --bench [--repeat 5]
    python benchmarks/certify_axisymmetric.py --large [--cases A,B]
    python benchmarks/certify_axisymmetric.py --scan [--jobs 2] [--out axi_scan.jsonl]
                                              [--variant max_dH=0.025 ...]

Default mode (the certification table): rerun ``simulate(..., geometry="axisymmetric")``
with the default numerics on every case of the reference file (``--quick``: 3 cases) in
one process and print case, reference, default, error %, time s (a cold run: it includes
the assembly of the ring matrix of that layer), and the error against the extrapolated
value.

``--study``: the convergence study that makes the references, with the levels of
benchmarks/convergence.py (plane) on the radial mesh (``ring_mesh`` is the r >= 0 half of
the plane graded mesh, so the *effective* element sizes, after the caps 0.0025 a and
0.02 a, are those of ``convergence.effective_sizes``):

* ``default``; ``default dt/4``, ``default dt/16`` (every step control -- max_ddelta,
  max_dH, max_dac_a0 -- divided by 4, 16);
* ``mesh/2``, ``mesh/2 dt/4``, ``mesh/f``, ``mesh/f dt/4``: both effective element sizes
  (edge and centre) divided by 2 and by f = 4 (f = 3 where the finest mesh would have more
  than ``convergence.FINEST_UNKNOWNS`` = 700 nodes, i.e. a/a0 = 129.69).

The *reference* of a case is its finest level, ``mesh/f dt/4``.  The *extrapolated*
value is as in convergence.py: Richardson with the observed order on (default dt/4,
mesh/2 dt/4, mesh/f dt/4) if monotone with 0.7 <= p <= 3 (else the finest, with its last
change as error bar), plus the default-mesh change dt/4 -> dt/16, capped at 1.  The
default's error is split into a mesh part (default dt/4 against the mesh limit) and a
time-step part (default against default dt/16).  Raw runs go to a JSON-lines file (a rerun
resumes); ``--write-refs`` records the references with their numerics in
docs/axisymmetric_reference.json.

``--bench``: the standard case (a/a0 64.85, b/a0 6.48, r 10, T2, k 0.1) warm, plane and
axisymmetric alternately in one process: one warm-up run each (it builds the layer
matrix), then the median of ``--repeat`` runs.  ``--large``: cold default runs of large
punches (a/a0 = 129.69 and 300) and their cost.  ``--scan``: thin layers (b/a0 <= 1;
bonded nu = 0.45 up to 3.24), 13 rates, the default against the default mesh at dt/16:
the sampling error of the smooth cohesive peak, which a few cases cannot bound.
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
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from convergence import (DEF, DT4, DT16, SIGMA_MAX, effective_sizes,  # noqa: E402
                         extrapolate, finest_factor, load, markdown, observed_order,
                         parse_variant, provenance, reference_row, run_tasks,
                         cost_guess)

REFS = os.path.join(HERE, "..", "docs", "axisymmetric_reference.json")
GEOMETRY = "axisymmetric"
A32, A64, A130 = 32.42, 64.85, 129.69
#: elastic runs only need sigma_po: stop right after the peak (as the plane studies do)
ELASTIC_STOP = 0.95


def _case(a_a0, b_a0, rate, protocol="T2", k=0.1, foundation="frictionless", note=""):
    c = dict(a_a0=a_a0, b_a0=b_a0, rate=rate, protocol=protocol, k=k, foundation=foundation,
             nu=0.45 if foundation == "bonded" else None, note=note, numerics={})
    if k == 1.0:
        c["numerics"] = {"stop_below": ELASTIC_STOP}
    return c


CASES = {
    # viscoelastic k = 0.1, T2, frictionless: the standard case, rates, thicknesses
    "std": _case(A64, 6.48, 10.0, note="standard case"),
    "r0.1": _case(A64, 6.48, 0.1),
    "r1": _case(A64, 6.48, 1.0),
    "r100": _case(A64, 6.48, 100.0),
    "b0.3": _case(A64, 0.3, 10.0),
    "b1": _case(A64, 1.0, 10.0),
    "b32": _case(A64, 32.42, 10.0),
    "b300": _case(A64, 300.0, 10.0),
    "b300-r0.1": _case(A64, 300.0, 0.1),
    "a32-b3.24": _case(A32, 3.24, 10.0),
    "a32-b0.3-r0.1": _case(A32, 0.3, 0.1),
    "a32-b300-r100": _case(A32, 300.0, 100.0),
    "a130-b6.48": _case(A130, 6.48, 10.0),
    "a130-b300-r0.1": _case(A130, 300.0, 0.1),
    "a130-b0.3-r100": _case(A130, 0.3, 100.0),
    # another protocol of Table 1
    "T5-b0.32": _case(A64, 0.3242, 10.0, protocol="T5"),
    "T5-b6.48": _case(A64, 6.48, 10.0, protocol="T5"),
    # elastic E0 (k = 1), stop_below = 0.95
    "E0-b6.48": _case(A64, 6.48, 10.0, k=1.0, note="elastic E0"),
    "E0-b32": _case(A64, 32.42, 10.0, k=1.0, note="elastic E0"),
    "E0-b300": _case(A64, 300.0, 10.0, k=1.0, note="elastic E0"),
    # bonded base, nu = 0.45
    "bd-std": _case(A64, 6.48, 10.0, foundation="bonded"),
    "bd-b0.3": _case(A64, 0.3, 10.0, foundation="bonded"),
    "bd-b32-r0.1": _case(A64, 32.42, 0.1, foundation="bonded"),
    "bd-b300-r0.1": _case(A64, 300.0, 0.1, foundation="bonded"),
    "bd-a32-b3.24-r100": _case(A32, 3.24, 100.0, foundation="bonded"),
    "bd-T5-b6.48": _case(A64, 6.48, 10.0, protocol="T5", foundation="bonded"),
    "bd-E0-b6.48": _case(A64, 6.48, 10.0, k=1.0, foundation="bonded", note="elastic E0"),
    "bd-E0-b32": _case(A64, 32.42, 10.0, k=1.0, foundation="bonded", note="elastic E0"),
}
QUICK = ["std", "b0.3", "bd-std"]
#: large punches (--large): cost of the default
LARGE = {
    "a130-b6.48": _case(A130, 6.48, 10.0),
    "a300-b6.48": _case(300.0, 6.48, 10.0),
    "a300-b300-r0.1": _case(300.0, 300.0, 0.1),
    "a300-E0-b6.48": _case(300.0, 6.48, 10.0, k=1.0),
}


# ----------------------------------------------------------------------------- levels
def levels(case):
    """[(label, numerics kwargs)] of a case (see the module docstring)."""
    he, hc = effective_sizes(case["a_a0"])
    f = finest_factor(case["a_a0"])
    mesh = lambda g: dict(edge_a0=he / g, center_a0=hc / g)  # noqa: E731
    return [("default", {}), ("default dt/4", dict(DT4)), ("default dt/16", dict(DT16)),
            ("mesh/2", mesh(2)), ("mesh/2 dt/4", {**mesh(2), **DT4}),
            (f"mesh/{f}", mesh(f)), (f"mesh/{f} dt/4", {**mesh(f), **DT4})]


def sim_kwargs(case, kw=None):
    """Keyword arguments of simulate for a case and extra numerics."""
    out = dict(protocol=case["protocol"], k=case["k"], Sigma0=0.05,
               foundation=case["foundation"], geometry=GEOMETRY, **case["numerics"])
    if case["nu"] is not None:
        out["nu"] = case["nu"]
    out.update(kw or {})
    return out


def run_one(task):
    name, c, label, kw = task
    import adhesion_db as adb
    t0 = time.perf_counter()
    try:
        ds = adb.simulate(c["a_a0"], c["b_a0"], c["rate"], **sim_kwargs(c, kw))
        rec = dict(sigma_po=float(ds.sigma_mean.max()), status=str(ds.status_message.values),
                   n_steps=int(ds.n_steps), n_newton=int(ds.n_newton),
                   n_rejected=int(ds.attrs["n_rejected"]), n_snaps=int(ds.attrs["n_snaps"]),
                   n_unknowns=int(ds.attrs["n_nodes"]), wall_time=float(ds.wall_time),
                   error_estimate=float(ds.error_estimate))
    except Exception as exc:      # a failing run is a result too
        rec = dict(sigma_po=float("nan"), status=f"error: {type(exc).__name__}: {exc}",
                   wall_time=time.perf_counter() - t0)
    rec["elapsed"] = time.perf_counter() - t0
    return dict(case=name, level=label, kw=kw, **rec)


def run_all(names, path, jobs):
    done = load(path)
    tasks = [(n, CASES[n], lab, kw) for n in names for lab, kw in levels(CASES[n])
             if (n, lab) not in done]
    tasks.sort(key=lambda t: -cost_guess(t[1], t[2]))
    return run_tasks(tasks, path, jobs, run_one, done)


# ----------------------------------------------------------------------------- analysis
def analyse(name, res):
    c = CASES[name]
    row, f, _ = reference_row(name, c, res)
    row.pop("dt_corr")
    row["foundation"] = c["foundation"]
    row["err_refined_pct"] = 100 * (row["default"] / row["finest_dt4"] - 1)
    d = res.get((name, "default"), {})
    row.update(status=d.get("status", "missing"), n_unknowns=d.get("n_unknowns"),
               wall_default=d.get("wall_time"), n_steps=d.get("n_steps"),
               n_snaps=d.get("n_snaps"))
    fl = res.get((name, f"mesh/{f} dt/4"), {})
    row.update(n_unknowns_finest=fl.get("n_unknowns"), wall_finest=fl.get("wall_time"),
               n_steps_finest=fl.get("n_steps"))
    ok = ("detached", "not detached: stopped after pull-off")
    bad = [lab for (n, lab), r in res.items()
           if n == name and not str(r.get("status", "")).startswith(ok)]
    row["not_detached"] = ",".join(bad)
    return row


MAIN_COLS = [("case", "case", ""), ("a/a0", "a_a0", ".4g"), ("b/a0", "b_a0", ".4g"),
             ("r", "rate", "g"), ("k", "k", "g"), ("prot", "protocol", ""),
             ("base", "foundation", ""),
             ("default", "default", ".6f"), ("mesh/2", "mesh2", ".6f"),
             ("mesh/f", "finest", ".6f"), ("f", "finest_level", "d"),
             ("dflt dt/4", "default_dt4", ".6f"), ("dflt dt/16", "default_dt16", ".6f"),
             ("mesh/2 dt/4", "mesh2_dt4", ".6f"), ("mesh/f dt/4 (ref)", "finest_dt4", ".6f"),
             ("p", "p", ".2f"), ("method", "method", ""),
             ("extrapolated", "extrapolated", ".6f"), ("+- %", "err_bar_pct", ".3f"),
             ("err vs ref %", "err_refined_pct", "+.3f"),
             ("err vs extrap %", "err_default_pct", "+.3f"),
             ("of it: mesh %", "mesh_err_default_pct", "+.3f"),
             ("time step %", "dt_err_default_pct", "+.3f")]
EXTRA_COLS = [("case", "case", ""), ("unknowns", "n_unknowns", ""),
              ("steps", "n_steps", ""), ("snaps", "n_snaps", ""),
              ("wall dflt s", "wall_default", ".2f"), ("status", "status", ""),
              ("finest unknowns", "n_unknowns_finest", ""),
              ("finest steps", "n_steps_finest", ""),
              ("wall finest dt/4 s", "wall_finest", ".0f"),
              ("runs not detached", "not_detached", "")]


def report(names, res):
    rows = [analyse(n, res) for n in names]
    print("\n## sigma_po per refinement level (f: finest refinement factor)\n")
    print(markdown(rows, MAIN_COLS))
    print("\n## runs (wall times on a shared machine: indicative)\n")
    print(markdown(rows, EXTRA_COLS))
    for key, what in (("err_refined_pct", "the refined reference (mesh/f dt/4)"),
                      ("err_default_pct", "the extrapolated value")):
        errs = [(abs(r[key]), r["case"]) for r in rows if math.isfinite(r[key])]
        if errs:
            e, c = max(errs)
            over = [f"{cc} ({ee:.3f} %)" for ee, cc in sorted(errs, reverse=True) if ee > 0.5]
            print(f"\nmax |error| of the default against {what}: {e:.3f} % ({c}); "
                  f"cases over 0.5 %: {', '.join(over) if over else 'none'}")
    return rows


def write_refs(names, res, path):
    """docs/axisymmetric_reference.json: per case its parameters, the reference (finest
    level) with its numerics, the extrapolated value, and every level."""
    import adhesion_db as adb
    old = json.load(open(path)) if os.path.exists(path) else {"cases": {}}
    out = {"meta": {
        "what": "sigma_po = max(sigma_mean) of simulate(..., geometry='axisymmetric'): "
                "reference = finest level (mesh/f dt/4); extrapolated = Richardson on the "
                "mesh sequence at dt/4 plus the dt/4 -> dt/16 change of the default mesh "
                "(benchmarks/certify_axisymmetric.py --study)",
        "date": time.strftime("%Y-%m-%d"), "package": provenance(),
        "solver_version": adb.Numerics().to_attrs()["solver_version"],
        "default_numerics": DEF.to_dict(), "Sigma0": 0.05},
        "cases": dict(old.get("cases", {}))}
    for n in names:
        r = analyse(n, res)
        if not math.isfinite(r["finest_dt4"]):
            continue
        c = CASES[n]
        f = r["finest_level"]
        lev = {lab: res[(n, lab)]["sigma_po"] for lab, _ in levels(c) if (n, lab) in res}
        out["cases"][n] = {
            "case": {k: c[k] for k in ("a_a0", "b_a0", "rate", "protocol", "k", "foundation",
                                       "nu", "numerics")},
            "sigma_po": r["finest_dt4"],
            "numerics": {**DEF.to_dict(), **c["numerics"], **dict(levels(c))[f"mesh/{f} dt/4"]},
            "refinement": f"element sizes /{f}, time steps /4",
            "n_unknowns": res[(n, f"mesh/{f} dt/4")].get("n_unknowns"),
            "extrapolated": r["extrapolated"], "err_bar": r["err_bar"], "p": r["p"],
            "method": r["method"], "levels": lev}
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1, sort_keys=False)
        fh.write("\n")
    print(f"wrote {len(out['cases'])} references to {path}")


# ----------------------------------------------------------------------------- scan
#: thin layers detach uniformly: sigma_mean has a smooth, sharp peak (the LJ maximum
#: passed by all nodes at once), whose sampled maximum depends on where the steps fall,
#: so a few cases cannot bound that error (docs/convergence.md, plane).  The scan runs
#: the default and the default mesh at dt/16 (the reference, capped at 1) on many.
SCAN_RATES = tuple(float(f"{r:.4g}") for r in [10 ** (-1 + i / 4) for i in range(13)])


def scan_groups():
    """{(a_a0, b_a0, protocol, foundation): [case names]} and the cases."""
    cases, groups = {}, {}
    spec = ([(a, b, "T2", "frictionless") for a in (A32, A64, A130) for b in (0.3, 0.5, 1.0)]
            + [(A64, 0.3242, "T5", "frictionless")]
            + [(A64, b, "T2", "bonded") for b in (0.3, 1.0, 3.24)])
    for a, b, prot, fnd in spec:
        for r in SCAN_RATES:
            n = f"scan-{'bd-' if fnd == 'bonded' else ''}a{a:g}-b{b:g}-r{r:g}-{prot}"
            cases[n] = _case(a, b, r, protocol=prot, foundation=fnd)
            groups.setdefault((a, b, prot, fnd), []).append(n)
    return cases, groups


def _scan_levels(variants=()):
    return ([("default", {}), ("default dt/16", dict(DT16))]
            + [(f"var {v}", parse_variant(v)) for v in variants])


def _scan_group(task):
    """Runs of one (a, b) group in one process (the layer matrix is built once)."""
    todo, cases = task
    return [run_one((n, cases[n], lab, kw)) for n, lab, kw in todo]


def scan(path, jobs, variants=()):
    cases, groups = scan_groups()
    done = load(path)
    tasks = [([(n, lab, kw) for n in g for lab, kw in _scan_levels(variants)
               if (n, lab) not in done], cases) for g in groups.values()]
    tasks = [t for t in tasks if t[0]]
    print(f"thin-layer scan: {len(cases)} cases in {len(groups)} groups; "
          f"{sum(len(t[0]) for t in tasks)} runs to do", flush=True)
    t0 = time.perf_counter()
    with open(path, "a") as fh:
        pool = mp.get_context("spawn").Pool(jobs) if jobs > 1 else None
        it = pool.imap_unordered(_scan_group, tasks) if pool else map(_scan_group, tasks)
        for recs in it:
            for rec in recs:
                fh.write(json.dumps(rec) + "\n")
                done[(rec["case"], rec["level"])] = rec
            fh.flush()
            print(f"[{time.perf_counter() - t0:6.0f} s] group of {recs[0]['case']} done",
                  flush=True)
        if pool:
            pool.close()
            pool.join()
    for lab in ["default"] + [f"var {v}" for v in variants]:
        _scan_summary(cases, done, lab)


def _scan_summary(cases, done, lab):
    rows = []
    for n, c in cases.items():
        ref = min(done.get((n, "default dt/16"), {}).get("sigma_po", math.nan), SIGMA_MAX)
        d = done.get((n, lab), {})
        d0 = done.get((n, "default"), {})
        rows.append(dict(case=n, ref=ref, err=100 * (d.get("sigma_po", math.nan) / ref - 1),
                         bar=100 * d.get("error_estimate", math.nan),
                         found=c["foundation"], prot=c["protocol"],
                         steps=d.get("n_steps") or 0, steps0=d0.get("n_steps") or 0))
    summ = []
    for label, sel in (("all", lambda r: True),
                       ("frictionless T2", lambda r: r["found"] == "frictionless"
                        and r["prot"] == "T2"),
                       ("frictionless T5", lambda r: r["prot"] == "T5"),
                       ("bonded T2", lambda r: r["found"] == "bonded")):
        rr = [r for r in rows if sel(r) and math.isfinite(r["err"])]
        if not rr:
            continue
        e = sorted(abs(r["err"]) for r in rr)
        w = max(rr, key=lambda r: abs(r["err"]))
        summ.append(dict(set=label, n=len(rr), max=e[-1], worst=w["case"],
                         p95=e[min(len(e) - 1, int(0.95 * len(e)))], median=e[len(e) // 2],
                         over05=sum(x > 0.5 for x in e), over01=sum(x > 0.1 for x in e),
                         under=sum(abs(r["err"]) > r["bar"] for r in rr if math.isfinite(r["bar"])),
                         bars=sum(math.isfinite(r["bar"]) for r in rr),
                         steps=sum(r["steps"] for r in rr) / max(sum(r["steps0"] for r in rr), 1)))
    print(f"\n## thin-layer scan, {lab}: |error| % against the default mesh at "
          f"dt/16 (capped at 1); rates {SCAN_RATES[0]:g}-{SCAN_RATES[-1]:g} (13)\n")
    print(markdown(summ, [("cases", "set", ""), ("runs", "n", "d"), ("max abs err %", "max", ".3f"),
                          ("worst case", "worst", ""), ("95th pct %", "p95", ".3f"),
                          ("median %", "median", ".3f"), ("> 0.5 %", "over05", "d"),
                          ("> 0.1 %", "over01", "d"), ("bar < error", "under", "d"),
                          ("with a bar", "bars", "d"), ("steps / default", "steps", ".2f")]))
    return rows


# ----------------------------------------------------------------------------- modes
def header():
    import numpy as np
    load_avg = os.getloadavg() if hasattr(os, "getloadavg") else ("?",)
    print(f"# {time.strftime('%Y-%m-%d %H:%M')}, {platform.node()}, {os.cpu_count()} cpus "
          f"({platform.processor() or platform.machine()}), load {load_avg[0]:.2f}, "
          f"python {sys.version.split()[0]}, numpy {np.__version__}")
    print(f"# {provenance()}")


def certify(names, refs_path, record=False):
    """The default against the references: error, stored error bar, time; with record, the
    default's sigma_po and error bar are written into the references file ("default")."""
    import adhesion_db as adb
    from adhesion_db.physics.numerics import SOLVER_VERSION
    data = json.load(open(refs_path))
    refs = data["cases"]
    names = [n for n in names if n in refs]
    print(f"{'case':18s} {'reference':>10s} {'default':>10s} {'error %':>8s} {'time s':>7s}"
          f" {'extrap.':>10s} {'vs extr %':>9s} {'bar %':>7s} {'bar/err':>7s}")
    worst, worst_x, got = (0.0, ""), (0.0, ""), {}
    for n in names:
        ref = refs[n]
        c = ref["case"]
        t0 = time.perf_counter()
        ds = adb.simulate(c["a_a0"], c["b_a0"], c["rate"], **sim_kwargs(CASES[n]))
        t = time.perf_counter() - t0
        s = float(ds.sigma_mean.max())
        bar = float(ds.error_estimate)
        err = 100 * (s / ref["sigma_po"] - 1)
        errx = 100 * (s / ref["extrapolated"] - 1)
        worst, worst_x = max(worst, (abs(err), n)), max(worst_x, (abs(errx), n))
        got[n] = {"sigma_po": s, "error_estimate": bar, "time_s": t}
        ratio = 100 * bar / max(abs(errx), 1e-12)
        print(f"{n:18s} {ref['sigma_po']:10.6f} {s:10.6f} {err:+8.3f} {t:7.2f}"
              f" {ref['extrapolated']:10.6f} {errx:+9.3f} {100 * bar:7.3f} {ratio:7.1f}",
              flush=True)
    print(f"max |error| of the default against the refined reference: {worst[0]:.3f} % "
          f"({worst[1]}); against the extrapolated one: {worst_x[0]:.3f} % ({worst_x[1]})")
    if record:
        data["default"] = {"solver_version": SOLVER_VERSION, "date": time.strftime("%Y-%m-%d"),
                           "numerics": DEF.to_dict(), "runs": got}
        with open(refs_path, "w") as fh:
            json.dump(data, fh, indent=1, sort_keys=False)
        print(f"# the default's values written to {refs_path}")
    return worst


def bench(repeat=5):
    """The standard case warm: plane and axisymmetric alternately in one process."""
    import adhesion_db as adb
    std = (64.85, 6.48, 10.0)
    out = {}
    for geo in ("plane", "axisymmetric"):
        t0 = time.perf_counter()
        ds = adb.simulate(*std, protocol="T2", k=0.1, geometry=geo)
        out[geo] = dict(cold=time.perf_counter() - t0, warm=[],
                        sigma_po=float(ds.sigma_mean.max()), n_steps=int(ds.n_steps),
                        n_nodes=int(ds.attrs["n_nodes"]))
    for _ in range(repeat):
        for geo in ("plane", "axisymmetric"):
            t0 = time.perf_counter()
            adb.simulate(*std, protocol="T2", k=0.1, geometry=geo)
            out[geo]["warm"].append(time.perf_counter() - t0)
    print(f"standard case a/a0 64.85, b/a0 6.48, r 10, T2, k 0.1; warm = median of {repeat} "
          f"after one warm-up run (the cold first run builds the layer matrix)")
    print(f"{'geometry':14s} {'sigma_po':>9s} {'nodes':>6s} {'steps':>6s} {'cold s':>7s} "
          f"{'warm s':>7s} {'min s':>6s} {'max s':>6s}")
    for geo, o in out.items():
        o["median"] = statistics.median(o["warm"])
        print(f"{geo:14s} {o['sigma_po']:9.6f} {o['n_nodes']:6d} {o['n_steps']:6d} "
              f"{o['cold']:7.2f} {o['median']:7.3f} {min(o['warm']):6.3f} {max(o['warm']):6.3f}")
    print(f"axisymmetric / plane (warm medians): "
          f"{out['axisymmetric']['median'] / out['plane']['median']:.2f}")
    return out


def large(names):
    import adhesion_db as adb
    print(f"{'case':18s} {'sigma_po':>9s} {'nodes':>6s} {'steps':>6s} {'snaps':>6s} "
          f"{'cold s':>7s} {'warm s':>7s}  status")
    for n in names:
        c = LARGE.get(n) or CASES[n]
        t = []
        for _ in range(2):
            t0 = time.perf_counter()
            ds = adb.simulate(c["a_a0"], c["b_a0"], c["rate"], **sim_kwargs(c))
            t.append(time.perf_counter() - t0)
        print(f"{n:18s} {float(ds.sigma_mean.max()):9.6f} {ds.attrs['n_nodes']:6d} "
              f"{int(ds.n_steps):6d} {ds.attrs['n_snaps']:6d} {t[0]:7.1f} {t[1]:7.1f}  "
              f"{ds.status_message.values}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    ap.add_argument("--cases", help="comma-separated case names")
    ap.add_argument("--refs", default=REFS)
    ap.add_argument("--study", action="store_true", help="the convergence study")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="axi_convergence.jsonl")
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument("--write-refs", action="store_true")
    ap.add_argument("--record", action="store_true",
                    help="write the default's sigma_po and error bar into --refs")
    ap.add_argument("--bench", action="store_true", help="warm time of the standard case")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--large", action="store_true", help="cost of large punches")
    ap.add_argument("--scan", action="store_true", help="the thin-layer peak-sampling scan")
    ap.add_argument("--variant", action="append", default=[],
                    help="with --scan: a variant of the default numerics, e.g. max_dH=0.025")
    a = ap.parse_args(argv)
    header()
    if a.scan:
        scan(a.out, a.jobs, tuple(a.variant))
        return
    if a.bench:
        bench(a.repeat)
        return
    if a.large:
        large(a.cases.split(",") if a.cases else list(LARGE))
        return
    names = QUICK if a.quick else (a.cases.split(",") if a.cases else list(CASES))
    unknown = [n for n in names if n not in CASES]
    if unknown:
        ap.error(f"unknown case(s) {unknown}; known: {', '.join(CASES)}")
    if a.study:
        print(f"# default numerics: {json.dumps(DEF.to_dict(), sort_keys=True)}")
        res = load(a.out) if a.table_only else run_all(names, a.out, a.jobs)
        report(names, res)
        if a.write_refs:
            write_refs(names, res, a.refs)
        return
    certify(names, a.refs, a.record)


if __name__ == "__main__":
    main()
