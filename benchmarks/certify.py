"""Certification of the default numerics: sigma_po against refined reference runs.

    python benchmarks/certify.py [--refs docs/convergence_reference.json] [--paper]

The references are the finest levels of benchmarks/convergence.py (graded mesh with both
element sizes divided by 4 -- by 3 at a/a0 = 129.69 -- and time steps divided by 4),
recorded in docs/convergence_reference.json.  This script reruns the default numerics
(and, with --paper, the paper's uniform M = 200) on the same cases in one process and
prints the error of each; it takes about a minute.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import adhesion_db as adb

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from convergence import CASES  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--refs", default=os.path.join(HERE, "..", "docs", "convergence_reference.json"))
    ap.add_argument("--paper", action="store_true", help="also the paper's M = 200")
    a = ap.parse_args(argv)
    refs = json.load(open(a.refs))
    print(f"# {time.strftime('%Y-%m-%d')}, {platform.processor() or platform.machine()}, "
          f"adhesion_db {adb.__version__}, solver {adb.Numerics().to_attrs()['solver_version']}")
    head = f"{'case':16s} {'reference':>10s} {'default':>10s} {'error %':>8s} {'time s':>7s}"
    print(head + ("  {:>10s} {:>8s}".format("M=200", "error %") if a.paper else ""))
    worst = 0.0
    for name, ref in refs.items():
        kw = {k: v for k, v in CASES[name].items() if k not in ("uniform", "note")}
        t0 = time.perf_counter()
        ds = adb.simulate(**kw)
        t = time.perf_counter() - t0
        s = float(ds.sigma_mean.max())
        err = 100 * (s / ref["sigma_po"] - 1)
        worst = max(worst, abs(err))
        line = f"{name:16s} {ref['sigma_po']:10.6f} {s:10.6f} {err:+8.3f} {t:7.2f}"
        if a.paper:
            sp = float(adb.simulate(**kw, M=200).sigma_mean.max())
            line += f"  {sp:10.6f} {100 * (sp / ref['sigma_po'] - 1):+8.3f}"
        print(line, flush=True)
    print(f"max |error| of the default: {worst:.3f} %")


if __name__ == "__main__":
    main()
