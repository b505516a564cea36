"""Wall pressure extrapolated from the water (Adami, Hu & Adams 2012, "A generalized wall boundary
condition for smoothed particle hydrodynamics", J. Comput. Phys. 231), in place of (9) for walls.

E-MPS gives a wall particle the pressure of its own number density, like a water particle (9).
A wall's number density counts the fixed lattice of its fellow wall and dummy particles and
whichever water particles stand over it, so its pressure jumps as they pass, and the first water
layers above a fixed wall settle into an alternation (the still tank's single layers alternate by
up to 16% of rho g H at l0 = 5 mm). Here, after (9) and before (3), each wall particle w takes instead the
pressure the water around it implies, its neighbours' pressures extrapolated over the distance
with the hydrostatic gradient:

    P_w = max(0, (sum_f P_f w_wf + rho0 sum_f g . (r_w - r_f) w_wf) / sum_f w_wf)

over the water particles f (fluid and inflow) within r_e, w of eq. (6), g the body force (a wall at
rest: no acceleration term). A wall particle with no water within r_e has P = 0. Dummy particles
keep completing number density only; the water's own pressure is (9) as before. With the pressure
smoothing also named, the smoothing acts after this and blends the walls' pressure too.
"""
from dataclasses import dataclass

import taichi as ti

from tmps.effects.base import Effect, EffectRuntime, Parameter, carried_by
from tmps.kinds import Kind
from tmps.weights import w

FLUID, WALL, INFLOW = int(Kind.FLUID), int(Kind.WALL), int(Kind.INFLOW)


@dataclass(frozen=True)
class ExtrapolatedWallPressure(Effect):
    name = "extrapolated_wall_pressure"
    step_order = 60
    parameters = (Parameter("extrapolated_wall_pressure", bool, False, "walls take P from the water around them, "
                            "not from (9)"),)


@ti.data_oriented
class WaterPressureAt:
    """The pressure that the water around a particle implies there, as above (also the rigid bodies'
    surface pressure, tmps/effects/bodies.py, with the local-minimum gradient)."""

    def __init__(self, solver):
        self.solver, self.particles = solver, solver.particles
        self.re, self.rho0 = solver.re, solver.rho0
        self.g = solver.g  # the body force (g_x, -g)

    @ti.func
    def _term(self, i, j, rij, r, inv_r):
        # rij = r_j - r_i, so g . (r_w - r_f) = -g . rij
        kind_j = self.particles[j].kind
        term = ti.math.vec3(0.0)
        if kind_j == FLUID or kind_j == INFLOW:  # only water's pressure is read: walls are being written
            weight = w(r, inv_r, self.re)
            term = ti.math.vec3(weight * self.particles[j].p, -weight * ti.math.vec2(self.g).dot(rij), weight)
        return term

    @ti.func
    def at(self, lists: ti.template(), i):
        """P at particle i from the water within r_e (0 if none)."""
        s = self.solver.grid.neighbour_sum_without_dummies(lists, self.particles, i, self._term, ti.math.vec3(0.0))
        p = 0.0
        if s[2] > 0.0:
            p = ti.max((s[0] + self.rho0 * s[1]) / s[2], 0.0)
        return p


@carried_by(ExtrapolatedWallPressure)
@ti.data_oriented
class ExtrapolatedWallPressureRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        self.water = WaterPressureAt(solver)

    @ti.kernel
    def _extrapolate(self, lists: ti.template()):
        for i in range(self.solver.state.n_live[None]):
            if self.particles[i].kind == WALL:  # reads water particles' pressure only: no race
                self.particles[i].p = self.water.at(lists, i)

    def after_pressure(self) -> None:
        self._extrapolate(self.solver.grid.lists)
