"""adhesion_db: a rigid flat punch pulled off an adhesive viscoelastic layer.

Boundary-element simulations (section 4 of Maghami, Ciavarella & Papangelo), labelled
xarray/netCDF stores of parameter sweeps, the analysis quantities of section 5 and the
Greenwood / Persson-Brener crack theories with their finite-size corrections.
"""
__version__ = "0.1.0"

from .protocol import PRESETS, Trapezoid  # noqa: E402,F401
from .numerics import Numerics  # noqa: E402,F401
