"""Gravity and viscosity: the explicit terms of eq. (2), u* = u^n + dt (nu <lap u> + g), which the
core prediction kernel carries (tmps/solver.py). Naming them switches those terms on; naming
FreeSlip takes the wall particles out of the viscous term."""
from dataclasses import dataclass

from tmps.effects.base import Effect, Parameter


@dataclass(frozen=True)
class Gravity(Effect):
    """The body force (g_x, -g) of the scene's Physics (on where g > 0 or g_x != 0)."""

    name = "gravity"
    step_order = 0

    @classmethod
    def from_params(cls, p):
        return cls() if p.g > 0 or p.g_x != 0 else None


@dataclass(frozen=True)
class Viscosity(Effect):
    """nu <lap u> by the Laplacian model (4), with the scene's nu (on where nu > 0)."""

    name = "viscosity"
    step_order = 10
    parameters = (Parameter("viscosity", bool, True, "the viscous term nu <lap u> of eq. (4)"),)

    @classmethod
    def from_params(cls, p):
        return cls() if p.viscosity and p.nu > 0 else None


@dataclass(frozen=True)
class FreeSlip(Effect):
    """Free-slip walls: wall particles take no part in the Laplacian (4), so the walls exert no
    shear on the fluid (their pressure still holds it, eq. (3)). Without it the wall particles'
    zero velocity is the no-slip condition, held on their centre line."""

    name = "free_slip"
    step_order = 20
    parameters = (Parameter("free_slip", bool, False, "free-slip walls: no wall particles in (4); else no-slip"),)

    @classmethod
    def from_params(cls, p):
        return cls() if p.free_slip and Viscosity.from_params(p) is not None else None
