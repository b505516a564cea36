"""Gravity and viscosity: the explicit terms of eq. (2), u* = u^n + dt (nu <lap u> + g), which the
core prediction kernel carries (tmps/solver.py). Naming them switches those terms on; naming
FreeSlip takes the wall particles out of the viscous term."""
from dataclasses import dataclass

from tmps.effects.base import Effect


@dataclass(frozen=True)
class Gravity(Effect):
    """The body force (g_x, -g) of the scene's Physics."""

    name = "gravity"


@dataclass(frozen=True)
class Viscosity(Effect):
    """nu <lap u> by the Laplacian model (4), with the scene's nu."""

    name = "viscosity"


@dataclass(frozen=True)
class FreeSlip(Effect):
    """Free-slip walls: wall particles take no part in the Laplacian (4), so the walls exert no
    shear on the fluid (their pressure still holds it, eq. (3)). Without it the wall particles'
    zero velocity is the no-slip condition, held on their centre line."""

    name = "free_slip"
