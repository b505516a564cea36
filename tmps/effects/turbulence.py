"""Sub-particle-scale turbulence for MPS (Gotoh, Shibahara & Sakai 2001): a Smagorinsky eddy viscosity.

Each step, at r^n and before the prediction, every fluid particle takes the eddy viscosity

    nu_t,i = (C_s l0)^2 |S|_i,   |S| = sqrt(2 S_ab S_ab),   S = (G + G^T) / 2,
    G_ab,i = (d / n0_grad) sum_j (u_j,a - u_i,a) r_ij,b w'(r_ij) / r_ij^2

(G from the gradient operator of eq. (3) with its weights (5), (7); wall particles count with
their zero velocity, dummies not). The viscous term of eq. (2) then takes the pair's viscosity in
the Laplacian (4):

    <div((nu + nu_t) grad u)>_i = (2d / lambda0 n0) sum_j (nu + (nu_t,i + nu_t,j) / 2) (u_j - u_i) w_ij

with nu_t,j = nu_t,i where j is a wall particle. That is the eddy-viscosity closure of the SPS
stress; its isotropic part (2/3 k) goes with the pressure, as in Gotoh et al. ``smagorinsky`` is
C_s (0.12 by default, the value of SPH's SPS codes; Gotoh et al. used 0.1-0.2). The largest
nu_t / nu of the run is in the summary.
"""
from dataclasses import dataclass

import numpy as np
import taichi as ti

from tmps.effects.base import Effect, EffectRuntime, Parameter, carried_by
from tmps.errors import require
from tmps.kinds import Kind
from tmps.weights import w_grad

FLUID = int(Kind.FLUID)


@dataclass(frozen=True)
class Turbulence(Effect):
    name = "turbulence"
    step_order = 80
    parameters = (
        Parameter("turbulence", bool, False, "Smagorinsky's sub-particle-scale eddy viscosity in (4)"),
        Parameter("smagorinsky", float, 0.12, "the Smagorinsky constant C_s", field="smagorinsky", low=0, high=0.5,
                  open_low=True),
    )
    smagorinsky: float = 0.12  # C_s

    @classmethod
    def check_params(cls, p) -> None:
        super().check_params(p)
        require(not p.turbulence or p.viscosity, "turbulence", p.turbulence,
                "the eddy viscosity acts through the viscous term (4): it needs viscosity=true")


@carried_by(Turbulence)
@ti.data_oriented
class TurbulenceRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        ph = solver.physics
        self.re = ph.re
        self.nu = ph.nu
        self.grad_coeff = solver.grad_coeff  # d / n0_grad of eq. (3)
        self.length2 = (record.smagorinsky * ph.l0) ** 2
        self.nu_t = ti.field(float, shape=solver.state.capacity)
        self.step_max = ti.field(float, shape=())
        self.max_nu_t = 0.0

    @ti.func
    def _gradient_term(self, i, j, rij, r, inv_r):
        weight = w_grad(r, inv_r, self.re) * inv_r * inv_r  # over the particles that are not DUMMY
        du = self.particles[j].v - self.particles[i].v
        return weight * du.outer_product(rij)

    @ti.kernel
    def _eddy_viscosity(self, lists: ti.template()) -> float:
        self.step_max[None] = 0.0
        for i in range(self.solver.state.n_live[None]):
            self.nu_t[i] = 0.0
            if self.particles[i].kind == FLUID:
                g = self.grad_coeff * self.solver.grid.neighbour_sum_without_dummies(
                    lists, self.particles, i, self._gradient_term, ti.math.mat2(0.0))
                s = 0.5 * (g + g.transpose())
                nu_t = self.length2 * ti.sqrt(2.0 * (s * s).sum())
                self.nu_t[i] = nu_t
                ti.atomic_max(self.step_max[None], nu_t)
        return self.step_max[None]

    def before_predict(self) -> None:
        self.max_nu_t = max(self.max_nu_t, self._eddy_viscosity(self.solver.grid.lists))

    @ti.func
    def pair_viscosity(self, i, j):
        nu_t_j = ti.select(self.particles[j].kind == FLUID, self.nu_t[j], self.nu_t[i])
        return self.nu + 0.5 * (self.nu_t[i] + nu_t_j)

    def export_state(self) -> dict:
        return {"max_nu_t": np.array(self.max_nu_t)}

    def import_state(self, data: dict) -> None:
        if "max_nu_t" in data:
            self.max_nu_t = float(data["max_nu_t"])

    def figures(self) -> dict:
        return {"turbulence_max_nu_t_m2_per_s": self.max_nu_t,
                "turbulence_max_nu_t_over_nu": self.max_nu_t / self.nu if self.nu > 0 else None}
