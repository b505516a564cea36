"""Pressure smoothing against the checkerboard noise of the explicit pressure (9).

E-MPS takes each particle's pressure from its own number density, so P jumps from particle to
particle by far more than rho g l0 (the still tank's layers alternate, a jet's particles flicker
between P = 0 and a large P). After (9), each particle under pressure (P_i > 0) takes the mean of
its neighbours' and its own pressure, weighted with w of eq. (6) over the pairs and ``self_weight``
for itself, blended with its own value:

    P_i <- (1 - alpha) P_i + alpha (W_s P_i + sum_j w_ij P_j) / (W_s + sum_j w_ij)

with W_s = self_weight x (the mean w of a lattice neighbour, n0 / N_lattice). Dummy particles take
no part (they carry no pressure); particles at zero pressure (n <= n0: the free surface and the
jet) stay at zero, so the free-surface condition of (9) is kept. Acts after (9), before (3).
"""
from dataclasses import dataclass

import taichi as ti

from tmps.effects.base import Effect, EffectRuntime, Parameter, carried_by
from tmps.kinds import Kind
from tmps.neighbours import lattice_neighbours
from tmps.weights import w

DUMMY, VACANT = int(Kind.DUMMY), int(Kind.VACANT)


@dataclass(frozen=True)
class PressureSmoothing(Effect):
    name = "pressure_smoothing"
    step_order = 70
    parameters = (
        Parameter("pressure_smoothing", bool, False, "P blended with its neighbourhood's mean after (9)"),
        Parameter("smoothing_alpha", float, 1.0, "the pressure smoothing's blend", field="alpha", low=0, high=1, open_low=True),
        Parameter("smoothing_self_weight", float, 1.0, "the pressure smoothing's own-particle weight, in mean lattice neighbours",
                  field="self_weight", low=0, high=10),
    )
    alpha: float = 1.0  # blend: 0 keeps P of (9), 1 takes the neighbourhood mean
    self_weight: float = 1.0  # the particle's own weight, in units of a mean lattice neighbour's


@carried_by(PressureSmoothing)
@ti.data_oriented
class PressureSmoothingRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        ph = solver.physics
        neighbours = lattice_neighbours(ph.re / ph.l0)
        self.self_w = float(record.self_weight * ph.n0 / neighbours)
        self.alpha = float(record.alpha)
        self.re = ph.re
        self.smoothed = ti.field(float, shape=solver.state.capacity)

    @ti.func
    def _term(self, i, j, rij, r, inv_r):
        weight = w(r, inv_r, self.re)  # over the particles that are not DUMMY
        return ti.math.vec2(weight * self.particles[j].p, weight)

    @ti.kernel
    def _smooth(self, lists: ti.template()):
        for i in range(self.solver.state.n_live[None]):
            p_i = self.particles[i].p
            self.smoothed[i] = p_i
            if self.particles[i].kind != DUMMY and self.particles[i].kind != VACANT and p_i > 0.0:
                s = self.solver.grid.neighbour_sum_without_dummies(lists, self.particles, i, self._term,
                                                                   ti.math.vec2(0.0))
                mean = (self.self_w * p_i + s[0]) / (self.self_w + s[1])
                self.smoothed[i] = (1.0 - self.alpha) * p_i + self.alpha * mean
        for i in range(self.solver.state.n_live[None]):
            self.particles[i].p = self.smoothed[i]

    def after_pressure(self) -> None:
        self._smooth(self.solver.grid.lists)
