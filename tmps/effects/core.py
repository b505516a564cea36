"""Gravity and viscosity: the explicit terms of eq. (2), u* = u^n + dt (nu <lap u> + g), which the
core prediction kernel carries (tmps/solver.py). Naming them switches those terms on."""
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
