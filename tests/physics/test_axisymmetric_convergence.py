"""The certified default numerics of the circular punch (docs/certification_axisymmetric.md)
against the refined references of docs/axisymmetric_reference.json (both element sizes
/4, time steps /4, and their Richardson extrapolation: benchmarks/certify_axisymmetric.py
--study), on cheap cases."""
import json
import os

import pytest

import adhesion_db as adb
from adhesion_db.physics.greens import MAX_CENTER_A, MAX_EDGE_A

REFS = os.path.join(os.path.dirname(__file__), "..", "..", "docs",
                    "axisymmetric_reference.json")
#: the tolerance certified over the study's 28 cases (solver version 4: worst measured
#: 0.016 % against the extrapolated references, 0.058 % against the finest level)
TOL_PCT = 0.1


def _refs():
    if not os.path.exists(REFS):
        pytest.skip("docs/axisymmetric_reference.json not available (installed package)")
    with open(REFS) as fh:
        return json.load(fh)["cases"]


def _run(name, **kw):
    """sigma_po of a reference case; the run stops right after the peak (stop_below =
    0.95: the same steps up to the peak, so the same sigma_po, at half the cost)."""
    c = _refs()[name]["case"]
    args = dict(protocol=c["protocol"], k=c["k"], Sigma0=0.05, foundation=c["foundation"],
                geometry="axisymmetric", **{"stop_below": 0.95, **c["numerics"]})
    if c["nu"] is not None:
        args["nu"] = c["nu"]
    args.update(kw)
    return float(adb.simulate(c["a_a0"], c["b_a0"], c["rate"], **args).sigma_mean.max())


def _mesh_over(name, g):
    """Both effective element sizes of the default (after the caps of graded_mesh)
    divided by g."""
    a = _refs()[name]["case"]["a_a0"]
    d = adb.physics.numerics.Numerics()
    he = min(d.edge_a0, MAX_EDGE_A * a)
    hc = max(min(d.center_a0, MAX_CENTER_A * a), he)
    return dict(edge_a0=he / g, center_a0=hc / g)


@pytest.mark.parametrize("name", ["a32-b3.24", "bd-std"])
def test_default_within_certified_tolerance(name):
    data = json.load(open(REFS))
    ref = data["cases"][name]
    s = _run(name)
    err = 100 * (s / ref["extrapolated"] - 1)
    assert abs(err) < TOL_PCT, f"{name}: default {s:.6f} vs extrapolated {ref['extrapolated']:.6f}"
    # the certification is of this solver: the default reproduces the certified value
    # (steps are adaptive, so allow a few 1e-5 for roundoff moving a step)
    certified = data["default"]
    assert certified["solver_version"] == adb.physics.numerics.SOLVER_VERSION
    assert s == pytest.approx(certified["runs"][name]["sigma_po"], rel=2e-4), (
        f"{name}: the default ({s:.6f}) moved from the certified run: rerun "
        f"benchmarks/certify_axisymmetric.py --record")


def test_nodal_rule_converges_and_the_blend_cancels_its_leading_error():
    """r = 1, thick-ish layer: the crack tip in the relaxing material.  With the nodal rule
    of the interaction (nodal_weight = 1) the mesh error comes from below and is cut by
    more than 2 when both element sizes are halved (order ~1.9); the default blend of
    nodal and Gauss rules on the default mesh is closer than the nodal rule on the mesh
    halved."""
    name = "r1"
    ref = _refs()[name]["extrapolated"]
    nodal = _run(name, nodal_weight=1.0) / ref - 1
    nodal_half = _run(name, nodal_weight=1.0, **_mesh_over(name, 2)) / ref - 1
    blend = _run(name) / ref - 1
    assert nodal < 0 and nodal_half < 0
    assert abs(nodal_half) < 0.5 * abs(nodal), (nodal, nodal_half)
    assert abs(blend) < abs(nodal_half), (blend, nodal_half)


@pytest.mark.parametrize("name", ["a32-b3.24", "bd-std"])
def test_error_bar_covers_the_error_of_a_uniform_detachment(name):
    """The stored error bar of a (near-)uniform detachment of the circular punch is at
    least its error against the extrapolated reference (it was 0.0021 % against an error
    of 0.0024 % on a32-b3.24 with the strip's calibration)."""
    ref = _refs()[name]
    c = ref["case"]
    args = dict(protocol=c["protocol"], k=c["k"], Sigma0=0.05, foundation=c["foundation"],
                geometry="axisymmetric", stop_below=0.95)
    if c["nu"] is not None:
        args["nu"] = c["nu"]
    ds = adb.simulate(c["a_a0"], c["b_a0"], c["rate"], **args)
    err = abs(float(ds.sigma_mean.max()) / ref["extrapolated"] - 1)
    bar = float(ds.error_estimate)
    assert err <= bar < 1e-3, (err, bar)
