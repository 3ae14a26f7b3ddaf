"""Shared helpers of the studies: grids, output folders, stores with reuse, figures, tables.

Every study module (``adhesion-db study NAME``) parses the same options
(:func:`parse_args`):

``--out DIR``
    folder for the stores (netCDF) and figures (PNG).  Default: the stores under
    ``data/`` and the figures under ``docs/figures/`` of the repository (with ``--quick``:
    ``quick_output/`` in the current folder, so a smoke run never touches the shipped
    files).
``--paper-numerics``
    the paper's discretisation (uniform mesh, M = 200) instead of the certified default
    (graded mesh); its stores and figures carry the suffix ``_M200``.
``--quick``
    a tiny grid (a subset of the full one) for smoke tests; serial, no dask cluster.

Stores (:func:`ensure_store`) are made with ``adb.sweep``, so a rerun computes only what
its store lacks.  Before computing, a study copies every run it needs from the other
stores of its folder that hold it (same material, numerics and solver version; fields are
dropped when the target keeps none), so no run is ever computed twice across the studies:
e.g. the T2 runs of the history study at r = 10 are those of the thickness study.  The
copy goes through ``adb.sweep`` too (serial, with a runner that returns the stored run).
"""
from __future__ import annotations

import argparse
import math
import os
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import adhesion_db as adb
from adhesion_db.physics.numerics import SOLVER_VERSION, Numerics

# ---------------------------------------------------------------------------------- grids
#: the paper's material and punch (section 5)
A_A0 = 64.85
K = 0.1
SIGMA0 = 0.05
#: layer thicknesses b/a0 of the paper's figures: B = b/a = 0.005 (Fig. 4), 0.05, 0.1,
#: 0.2, 0.5 (Figs. 8-11), and 0.001, 0.25, 10 (Fig. 7)
B_FIG4 = 0.3242
B_CRACK = (3.2425, 6.485, 12.97, 32.425)
B_PROFILES = (0.06485, 16.2125, 648.5)
#: Fig. 6: ~log-spaced from the cohesive to the half-plane regime, containing every b/a0
#: the other studies use, so their runs are shared
B_THICK = (0.06485, 0.1, 0.15, 0.22, 0.3242, 0.47, 0.68, 1.0, 1.4, 2.0, 3.2425, 4.5, 6.485,
           9.0, 12.97, 16.2125, 22.0, 32.425, 45.0, 64.85, 90.0, 129.7, 200.0, 300.0, 450.0,
           648.5)
RATES_THICK = (0.1, 1.0, 10.0, 100.0)
#: Table 1 / Figs. 4-5: six protocols at r = 10, thicknesses 0.3 .. 300
PROTOCOLS = ("T1", "T2", "T3", "T4", "T5", "T6")
RATE_HISTORY = 10.0
B_HISTORY = (0.3242, 1.0, 3.2425, 6.485, 12.97, 32.425, 64.85, 129.7, 300.0)
#: Figs. 8-11: 20 unloading rates log-spaced from 0.1 to 100
RATES_CRACK = tuple(float(f"{v:.4g}") for v in np.geomspace(0.1, 100.0, 20))
#: inset of Fig. 9: max enhancement at r = 100 for three punches
A_ENH = (32.425, 64.85, 129.7)
B_ENH = (0.1, 0.3242, 0.68, 1.0, 2.0, 3.2425, 6.485, 9.0, 12.97, 22.0, 32.425)
RATE_ENH = 100.0
RATE_PROFILES = 100.0
#: elastic bound runs (k = 1) only need sigma_po: stop once sigma_mean fell below this
#: fraction of its peak (numerics.stop_below)
ELASTIC_STOP_BELOW = 0.95
ELASTIC_RATE = 10.0   # irrelevant for k = 1 (no time scale); any value

QUICK = {
    "b_thick": (0.3242, 6.485), "rates_thick": (10.0, 100.0),
    "b_history": (0.3242, 6.485),
    "b_crack": (6.485,), "rates_crack": (0.1, RATES_CRACK[9], 100.0),
    "a_enh": (32.425, 64.85), "b_enh": (0.3242, 6.485),
}

REPO = Path(__file__).resolve().parents[2]
FIG_STYLE = {
    "figure.dpi": 110, "savefig.dpi": 300, "font.size": 10, "axes.titlesize": 10,
    "axes.labelsize": 10, "legend.fontsize": 8, "legend.framealpha": 0.85,
    "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.5, "lines.markersize": 5,
}


def _in_clone() -> bool:
    """True when the package runs from a clone of the repository (docs/figures is there)."""
    return (REPO / "pyproject.toml").exists() and (REPO / "docs").is_dir()


def default_dirs() -> tuple[Path, Path]:
    """(stores, figures) of a study without --out: the shipped stores (so a rerun reuses
    them) and, in a clone, docs/figures of the repository, else ./figures."""
    from adhesion_db.database.locate import PACKAGE_DATA, shipped_data_dir
    stores = shipped_data_dir() or PACKAGE_DATA
    figs = REPO / "docs" / "figures" if _in_clone() else Path.cwd() / "figures"
    return stores, figs


# ------------------------------------------------------------------------------- context
@dataclass
class Context:
    """Where a study writes, with which numerics, and the bookkeeping of the runs."""

    store_dir: Path
    fig_dir: Path
    paper_numerics: bool = False
    quick: bool = False
    scheduler: object = None       # None: a local cluster made on first need; "serial"
    workers: int = 2
    log: list = field(default_factory=list)   # one dict per store touched
    pending_figures: list = field(default_factory=list)   # futures of figures being written
    _cluster: object = None
    _client: object = None
    _figures: object = None

    @property
    def suffix(self) -> str:
        return "_M200" if self.paper_numerics else ""

    @property
    def numerics(self) -> dict:
        """Arguments of adb.sweep/simulate selecting the numerics."""
        return {"M": 200, "mesh": "uniform"} if self.paper_numerics else {}

    @property
    def numerics_label(self) -> str:
        return "paper numerics: uniform mesh, M = 200" if self.paper_numerics else \
            "default numerics: graded mesh (certified)"

    def store(self, name) -> Path:
        return self.store_dir / f"{name}{self.suffix}.nc"

    def figure(self, name) -> Path:
        return self.fig_dir / f"{name}{self.suffix}.png"

    def grid(self, name, full):
        return QUICK[name] if self.quick else full

    # -- the dask cluster, made only when some run has to be computed
    def get_scheduler(self):
        if self.scheduler is not None:
            return self.scheduler
        if self._client is None:
            # one local cluster for all the sweeps of a study (adb.sweep would start and
            # stop one per store)
            from adhesion_db.database.cluster import start_local_cluster
            self._client, self._cluster = start_local_cluster(self.workers)
        return self._client

    # -- the figures, rendered in one background process (not with --quick)
    def figure_writer(self):
        if self.quick:
            return None
        if self._figures is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor
            self._figures = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context(
                "spawn"))
        return self._figures

    def wait_for_figures(self):
        """Wait until every figure is written; the first error of a figure is raised."""
        futures, self.pending_figures = self.pending_figures, []
        for f in futures:
            f.result()

    def close(self):
        try:
            self.wait_for_figures()
        finally:
            if self._figures is not None:
                self._figures.shutdown()
                self._figures = None
            if self._client is not None:
                self._client.close()
                self._cluster.close()
                self._client = self._cluster = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- totals
    @property
    def computed(self) -> int:
        return sum(e["computed"] for e in self.log)

    @property
    def copied(self) -> int:
        return sum(e["copied"] for e in self.log)


def make_parser(prog, description):
    ap = argparse.ArgumentParser(prog=prog, description=description)
    add_options(ap)
    return ap


def add_options(ap):
    """The options every study takes (also used by ``adhesion-db study``)."""
    ap.add_argument("--out", metavar="DIR", default=None,
                    help="folder for stores and figures (default: the shipped stores (adhesion_db/data), figures in "
                         "docs/figures/ of a clone or ./figures; with --quick: ./quick_output)")
    ap.add_argument("--paper-numerics", action="store_true",
                    help="the paper's uniform mesh with M = 200 (stores and figures get the "
                         "suffix _M200) instead of the certified default numerics")
    ap.add_argument("--quick", action="store_true",
                    help="a tiny grid (a subset of the full one), serial: for smoke tests")
    ap.add_argument("--workers", type=int, default=2,
                    help="worker processes of the local dask cluster (default: %(default)s)")
    ap.add_argument("--scheduler", default=None,
                    help="'serial', or the address of a running dask scheduler (default: a "
                         "local cluster; serial with --quick)")
    return ap


def context_from_args(args) -> Context:
    if args.out is not None:
        store_dir = fig_dir = Path(args.out)
    elif args.quick:
        store_dir = fig_dir = Path.cwd() / "quick_output"
    else:
        store_dir, fig_dir = default_dirs()
    store_dir.mkdir(parents=True, exist_ok=True)
    fig_dir.mkdir(parents=True, exist_ok=True)
    from adhesion_db.physics.validation import check_int
    workers = check_int("workers", args.workers, 1, 64)
    scheduler = args.scheduler
    if scheduler is None and args.quick:
        scheduler = "serial"
    return Context(store_dir=store_dir, fig_dir=fig_dir, paper_numerics=args.paper_numerics,
                   quick=args.quick, scheduler=scheduler, workers=workers)


def parse_args(prog, description, argv=None) -> Context:
    return context_from_args(make_parser(prog, description).parse_args(argv))


def study_main(name, doc, run, argv=None):
    """The ``main`` of a study module: parse the options, ``run(ctx)`` on a context whose
    cluster (if one was needed) is closed at the end, print the stores touched; returns
    what ``run`` returns (the key numbers)."""
    ctx = parse_args(f"adhesion-db study {name}", doc.splitlines()[0], argv)
    with ctx:
        out = run(ctx)
    summary(ctx, name)
    return out


# -------------------------------------------------------------------------------- stores
def _close(a, b):
    """The same number: the same coordinate of two stores (1e-9; user input is matched
    by adb's accessor at 1e-3)."""
    return math.isclose(float(a), float(b), rel_tol=1e-9)


def _stored_keys(ds):
    """{(b, a, r, protocol): status} of the runs a store Dataset holds (status != missing)."""
    st = np.asarray(ds["status"].values)
    out = {}
    for idx in zip(*np.nonzero(st)):
        i, j, m, n = (int(x) for x in idx)
        out[(float(ds.b_a0.values[i]), float(ds.a_a0.values[j]), float(ds.rate.values[m]),
             str(ds.protocol.values[n]))] = int(st[idx])
    return out


def _find(keys, key):
    for k in keys:
        if k[3] == key[3] and all(_close(x, y) for x, y in zip(k[:3], key[:3])):
            return k
    return None


def _open(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return adb.open_store(path)


def _same_identity(ds, k, Sigma0, fingerprint, fields, geometry="plane"):
    import json
    a = ds.attrs
    try:
        return (_close(a["k"], k) and _close(a["Sigma0"], Sigma0)
                and a.get("geometry", "plane") == geometry
                and a.get("foundation", "frictionless") == "frictionless"
                and a.get("numerics_fingerprint") == fingerprint
                and str(a.get("solver_version")) == SOLVER_VERSION
                and (not fields or json.loads(a.get("fields", "[]")) == list(fields)))
    except (KeyError, ValueError, TypeError):
        return False


_FIELD_VARS = ("p", "h", "t_snapshot", "x", "snapshot")


class _StoredRuns:
    """A sweep runner returning runs already stored elsewhere (in the calling process)."""

    def __init__(self, runs, strip_fields):
        self.runs = runs            # {key: (source Dataset, source key)}
        self.strip = strip_fields

    def __call__(self, a_a0, b_a0, rate, protocol, **_):
        from adhesion_db.database.store import get_run
        src_key = _find(self.runs, (b_a0, a_a0, rate, protocol.name))
        ds, (b, a, r, p) = self.runs[src_key]
        run = get_run(ds, b, a, r, p)
        if self.strip:
            run = run.drop_vars([v for v in _FIELD_VARS if v in run.variables])
        # the key asked for (the source may have rounded it differently in the last digit)
        return run.assign_coords(b_a0=float(b_a0), a_a0=float(a_a0), rate=float(rate))


def ensure_store(ctx: Context, name, *, a_a0, b_a0, rate, protocol=("T2",), k=K,
                 Sigma0=SIGMA0, fields=(), geometry="plane", **numerics_kw):
    """The store ``name`` holding the grid (the product of the lists), computing only what
    neither it nor another store of the folder holds.  Returns its Dataset.

    numerics: ``ctx.numerics`` (default or the paper's M = 200) plus ``numerics_kw``.
    """
    a_list, b_list, r_list = (list(np.atleast_1d(np.asarray(x, float))) for x in
                              (a_a0, b_a0, rate))
    protos = [protocol] if isinstance(protocol, str) else list(protocol)
    path = ctx.store(name)
    num = dict(ctx.numerics, **numerics_kw)
    fingerprint = Numerics.resolve(**num).fingerprint
    fields = tuple(fields)
    t0 = time.perf_counter()
    want = [(b, a, r, p) for b in b_list for a in a_list for r in r_list for p in protos]
    have = {}
    if path.exists():
        ds0 = _open(path)
        if not _same_identity(ds0, k, Sigma0, fingerprint, fields, geometry) or (
                not fields and ds0.attrs.get("fields", "[]") != "[]"):
            a = ds0.attrs
            raise RuntimeError(
                f"{path} holds runs of another material, numerics or solver version than "
                f"this study asks for (store: k={a.get('k')}, Sigma0={a.get('Sigma0')}, "
                f"numerics {a.get('numerics_fingerprint')}, solver {a.get('solver_version')}, "
                f"fields {a.get('fields')}; asked: k={k}, Sigma0={Sigma0}, numerics "
                f"{fingerprint}, solver {SOLVER_VERSION}, fields {list(fields)}): move it "
                f"away to recompute it, or write elsewhere with --out DIR")
        have = _stored_keys(ds0)
    missing = [key for key in want if _find(have, key) is None]
    entry = {"store": path.name, "runs": len(want), "computed": 0, "copied": 0, "failed": 0}
    common = dict(k=k, Sigma0=Sigma0, fields=fields, progress=False, geometry=geometry, **num)

    # 1. copy what other stores of the folder hold
    if missing:
        sources = {}
        for other in sorted(ctx.store_dir.glob("*.nc")):
            if other.resolve() == path.resolve() or not missing:
                continue
            try:
                ds = _open(other)
            except Exception:
                continue
            if not _same_identity(ds, k, Sigma0, fingerprint, fields, geometry):
                continue
            keys = _stored_keys(ds)
            for key in list(missing):
                src = _find(keys, key)
                if src is not None and keys[src] in (1, 2):   # detached / not detached
                    sources[key] = (ds, src)
                    missing.remove(key)
        groups = {}
        for (b, a, r, p) in sources:
            groups.setdefault((a, r, p), []).append(b)
        for (a, r, p), bs in groups.items():
            runner = _StoredRuns({key: sources[key] for key in sources
                                  if key[1:] == (a, r, p)}, strip_fields=not fields)
            adb.sweep(path, a_a0=[a], b_a0=bs, rate=[r], protocol=[p], scheduler="serial",
                      runner=runner, **common)
        entry["copied"] = len(sources)

    # 2. compute the rest (thick layers and slow rates first: the longest runs lead)
    if missing:
        order_b = sorted({key[0] for key in missing}, reverse=True)
        order_r = sorted({key[2] for key in missing})
        sched = ctx.get_scheduler()
        print(f"[{name}{ctx.suffix}] computing {len(missing)} runs "
              f"({'serial' if sched == 'serial' else 'dask'})", flush=True)
        # the product of the missing coordinates: runs already stored are skipped by sweep
        adb.sweep(path, a_a0=sorted({key[1] for key in missing}), b_a0=order_b,
                  rate=order_r, protocol=[p for p in protos if any(key[3] == p for key in missing)],
                  scheduler=sched, **common)
        entry["computed"] = len(missing)
    ds = _open(path)
    st = _stored_keys(ds)
    entry["failed"] = sum(1 for key in want if st.get(_find(st, key)) == 3)
    entry["seconds"] = time.perf_counter() - t0
    ctx.log.append(entry)
    if entry["computed"] or entry["copied"]:
        print(f"[{name}{ctx.suffix}] {path}: {entry['computed']} runs computed, "
              f"{entry['copied']} copied from other stores, {len(want)} in the grid "
              f"({entry['seconds']:.1f} s)", flush=True)
    return ds


def select(ds, **coords):
    """``ds.adb.sel``: the runs at these coordinates (lists keep their order)."""
    return ds.adb.sel(**coords)


def pulloff(ds, **coords):
    """adb.pulloff of the runs of ``ds`` selected by ``coords`` (see :func:`select`)."""
    sub = select(ds, **coords) if coords else ds
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return adb.pulloff(sub)


def elastic_stores(ctx: Context, b_list, a_a0=A_A0, k=K, geometry="plane", prefix=""):
    """sigma_po of the elastic bounds at the thicknesses ``b_list`` (b/a0 of the relaxed
    material): E0 = a k = 1 run at (a/a0, b/a0); E_inf = a k = 1 run at (k a/a0, k b/a0)
    (a0 scales with the modulus: a0(E_inf) = a0/k).  Returns (sigma_E0, sigma_Einf) as
    numpy arrays over b_list."""
    b_list = list(b_list)
    kw = dict(rate=[ELASTIC_RATE], protocol=["T2"], k=1.0, stop_below=ELASTIC_STOP_BELOW,
              geometry=geometry)
    e0 = ensure_store(ctx, prefix + "elastic_E0", a_a0=[a_a0], b_a0=b_list, **kw)
    einf = ensure_store(ctx, prefix + "elastic_Einf", a_a0=[round(a_a0 * k, 10)],
                        b_a0=[round(b * k, 10) for b in b_list], **kw)
    s0 = pulloff(e0, b_a0=b_list, a_a0=a_a0, rate=ELASTIC_RATE, protocol="T2").sigma_po
    si = pulloff(einf, b_a0=[round(b * k, 10) for b in b_list], a_a0=round(a_a0 * k, 10),
                 rate=ELASTIC_RATE, protocol="T2").sigma_po
    return np.asarray(s0.values, float), np.asarray(si.values, float)


# ------------------------------------------------------------------------------- figures
def plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as pyplot
    pyplot.rcParams.update(FIG_STYLE)
    return pyplot


def _write_figure(fig, path, note):
    """Render ``fig`` to ``path`` (PNG, 300 dpi) and its PDF twin, ``note`` in the metadata."""
    for p, key in ((path, "Description"), (path.with_suffix(".pdf"), "Subject")):
        fig.savefig(p, bbox_inches="tight", pad_inches=0.03, metadata={key: note})
    return path


def _write_pickled_figure(data, path, note):
    import pickle
    plt()                                   # the Agg backend and the style in this process
    return _write_figure(pickle.loads(data), path, note)


def save(fig, ctx: Context, name):
    """Save ``fig`` as PNG (300 dpi) and PDF (vector) in the figure folder; the numerics
    go into the files' metadata (Description), not onto the figure; returns the PNG's
    path.  Outside ``--quick`` the rendering (most of a study's time when no run is
    computed) goes to a background process of ``ctx`` while the study goes on; the context
    waits for it on exit."""
    import pickle

    import matplotlib.pyplot as pyplot
    path = ctx.figure(name)
    note = f"adhesion_db {adb.__version__}, {ctx.numerics_label}" + (
        ", QUICK grid" if ctx.quick else "")
    writer = ctx.figure_writer()
    if writer is None:
        _write_figure(fig, path, note)
        print(f"figure: {path}", flush=True)
    else:
        from adhesion_db.database.cluster import main_not_reimported
        with main_not_reimported():         # the process starts on the first submit
            fut = writer.submit(_write_pickled_figure, pickle.dumps(fig), path, note)
        fut.add_done_callback(lambda f: f.exception() is None and print(
            f"figure: {f.result()}", flush=True))
        ctx.pending_figures.append(fut)
    pyplot.close(fig)
    return path


def _log_tick_label(v, _):
    """0.1, 1, 10 ... as plain numbers, 10^k beyond (module level: figures pickle)."""
    if v <= 0:
        return ""
    if 1e-3 <= v < 1e4:
        return f"{v:g}"
    e = math.log10(v)
    return f"$10^{{{int(round(e))}}}$" if abs(e - round(e)) < 1e-9 else f"{v:.0e}"


def log_axis(axis, minor_labels=False):
    """A log axis labelled 0.1, 1, 10 (not 10^-1) and no minor-tick labels cluttering it."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    fmt = FuncFormatter(_log_tick_label)
    axis.set_major_locator(LogLocator(base=10.0, subs=(1.0,) if not minor_labels else
                                      (1.0, 2.0, 5.0)))
    axis.set_major_formatter(fmt)
    axis.set_minor_formatter(NullFormatter())


def loglog(ax, x=True, y=True, minor_y=False):
    if x:
        ax.set_xscale("log")
        log_axis(ax.xaxis)
    if y:
        ax.set_yscale("log")
        log_axis(ax.yaxis, minor_labels=minor_y)


#: colours of the paper where it names them (Fig. 6: black, green, red, pink; Figs. 8-11:
#: blue, orange, yellow, purple)
RATE_STYLE = {0.1: ("k", "D"), 1.0: ("tab:green", "o"), 10.0: ("tab:red", "s"),
              100.0: ("m", "^")}
CRACK_COLORS = ("tab:blue", "tab:orange", "goldenrod", "tab:purple")
PROTOCOL_STYLE = {"T1": ("tab:blue", "-", "o"), "T2": ("k", "-", "s"),
                  "T3": ("tab:red", "-", "^"), "T4": ("tab:blue", "--", "v"),
                  "T5": ("k", "--", "D"), "T6": ("tab:red", "--", "x")}


# -------------------------------------------------------------------------------- tables
def table(title, rows, columns=None, fmt="{:.4g}"):
    """Print ``rows`` (list of dicts) as an aligned text table under ``title``; returns the
    text."""
    if not rows:
        text = f"\n{title}\n  (no rows)\n"
        print(text, flush=True)
        return text
    columns = columns or list(rows[0])

    def cell(v):
        if isinstance(v, (float, np.floating)):
            return "nan" if not np.isfinite(v) else fmt.format(float(v))
        return str(v)
    cells = [[cell(r.get(c, "")) for c in columns] for r in rows]
    width = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    lines = [title, "  ".join(c.rjust(w) for c, w in zip(columns, width)),
             "  ".join("-" * w for w in width)]
    lines += ["  ".join(v.rjust(w) for v, w in zip(row, width)) for row in cells]
    text = "\n" + "\n".join(lines) + "\n"
    print(text, flush=True)
    return text


def loglog_slope(x, y):
    """Least-squares slope of ln y against ln x and its standard error."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 3:
        return math.nan, math.nan
    X, Y = np.log(x[ok]), np.log(y[ok])
    A = np.vstack([X, np.ones_like(X)]).T
    coef, res, *_ = np.linalg.lstsq(A, Y, rcond=None)
    r = Y - A @ coef
    s2 = float(r @ r) / (len(X) - 2)
    cov = s2 * np.linalg.inv(A.T @ A)
    return float(coef[0]), float(np.sqrt(cov[0, 0]))


def summary(ctx: Context, title):
    """Print the bookkeeping of the stores a study touched."""
    rows = [dict(store=e["store"], grid=e["runs"], computed=e["computed"],
                 copied=e["copied"], failed=e["failed"]) for e in ctx.log]
    table(f"{title}: stores ({ctx.store_dir})", rows)
