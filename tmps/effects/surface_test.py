"""A second free-surface test: the deviation of the neighbours' centroid (after Khayyer, Gotoh &
Shao 2009), so that water inside the flow is not treated as free surface for its low number density alone.

E-MPS's pressure (9) is zero wherever n < n0: at the free surface, where the neighbourhood is cut
off, but also inside the water wherever the particles have drawn apart (a stretching jet, a shear
layer), which then feels no pull back and stays expanded. Here, after (9), each water particle with
n_i < n0 is tested again: the centroid of its neighbours (every kind, weighted with w of eq. (6))
lies within ``shift`` l0 of it when its neighbourhood is complete,

    |sum_j w_ij (r_j - r_i)| / sum_j w_ij < shift * l0,

and then it is inside the water and takes (9) without the cut at zero, P_i = c^2 (rho_i - rho0) < 0;
otherwise it is at the free surface and keeps P_i = 0. On the perfect lattice with r_e = 2.1 l0 the
deviation is 0.49 l0 on the surface row and 0.015 l0 one row below, hence ``shift`` = 0.2 by default.
"""
from dataclasses import dataclass

import numpy as np
import taichi as ti

from tmps.effects.base import Effect, EffectRuntime, Parameter, carried_by
from tmps.kinds import Kind
from tmps.state import DeviceCount
from tmps.weights import w

FLUID = int(Kind.FLUID)


@dataclass(frozen=True)
class CentroidSurfaceTest(Effect):
    name = "surface_test"
    step_order = 50
    parameters = (
        Parameter("surface_test", bool, False, "the second free-surface test: water with n < n0 but a complete "
                  "neighbourhood keeps P < 0"),
        Parameter("surface_shift", float, 0.2, "the surface test's largest centroid deviation inside the water, in l0", field="shift",
                  low=0, high=1, open_low=True, open_high=True),
    )
    shift: float = 0.2  # the largest centroid deviation of a particle inside the water, in l0


@carried_by(CentroidSurfaceTest)
@ti.data_oriented
class CentroidSurfaceTestRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        ph = solver.physics
        self.re, self.n0 = ph.re, ph.n0
        self.shift = record.shift * ph.l0
        self.interior = DeviceCount()  # particle-steps inside the water with n < n0

    @ti.func
    def _term(self, i, j, rij, r, inv_r):
        weight = w(r, inv_r, self.re)
        return ti.math.vec3(weight * rij, weight)

    @ti.kernel
    def _retest(self, lists: ti.template()):
        for i in range(self.solver.state.n_live[None]):
            n = self.particles[i].n
            if self.particles[i].kind == FLUID and n < self.n0:  # writes its own pressure only: no race
                s = self.solver.grid.neighbour_sum(lists, self.particles, i, self._term, ti.math.vec3(0.0))
                centroid = ti.math.vec2(s[0], s[1]) / ti.max(s[2], 1e-30)
                if s[2] > 0.0 and centroid.norm() < self.shift:
                    self.particles[i].p = self.solver.pressure_of(n)  # (9) without its cut: < 0
                    self.interior.device[None] += 1

    def after_pressure(self) -> None:
        self._retest(self.solver.grid.lists)
        self.interior.step()

    def export_state(self) -> dict:
        return {"interior_particle_steps": np.array(self.interior.total, np.int64)}

    def import_state(self, data: dict) -> None:
        if "interior_particle_steps" in data:
            self.interior.reset(data["interior_particle_steps"])

    def figures(self) -> dict:
        return {"surface_test_interior_particle_steps": self.interior.total}
