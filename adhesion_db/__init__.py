"""adhesion_db: a rigid flat punch pulled off an adhesive viscoelastic layer.

Boundary-element simulations (section 4 of Maghami, Ciavarella & Papangelo), labelled
xarray/netCDF stores of parameter sweeps, the analysis quantities of section 5 and the
Greenwood / Persson-Brener crack theories with their finite-size corrections.

    import adhesion_db as adb
    run = adb.simulate(a_a0=64.85, b_a0=6.48, rate=10.0, protocol="T2", k=0.1, Sigma0=0.05)
    adb.pulloff(run)
"""
__version__ = "0.1.0"

from .protocol import PRESETS, Trapezoid  # noqa: E402,F401
from .numerics import Numerics  # noqa: E402,F401
from .viscoelastic import CreepCompliance, standard_linear_solid  # noqa: E402,F401
from .solver import simulate  # noqa: E402,F401
from .analysis import pulloff  # noqa: E402,F401
from .store import open_store  # noqa: E402,F401
from .sweep import sweep  # noqa: E402,F401
from . import theory, fit  # noqa: E402,F401
from .materials import Geometry, Material, load_toml  # noqa: E402,F401
from .compare import catalog, compare, fit_measurements, read_measurements, read_tests  # noqa: E402,F401
