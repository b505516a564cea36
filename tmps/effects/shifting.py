"""Particle shifting (Lind, Xu, Stansby & Rogers 2012, J. Comput. Phys. 231, after Xu, Stansby &
Laurence 2009): each water particle is moved a little down the gradient of the particles'
concentration, so that the particles stay evenly spread where the flow would bunch them or open
voids, and the lattice they started on does not persist.

Before each step's prediction, at r^n, water particle i moves by

    dr_i = -D grad C_i,   D = A l0 |u_i| dt,   grad C_i = d / n0 sum_j 2 r_ij w(|r_ij|) / |r_ij|^2

(the gradient (3)'s operator applied to a concentration of one on every particle, walls included,
dummies not summed: it points toward the crowded side), A = ``shifting_coefficient``. Near the
free surface (n_i < ``shifting_surface`` n0) only the part of dr_i along the surface is kept
(Lind et al.'s free-surface treatment: the normal there is -grad C / |grad C|), so that the surface
is not pulled outward. The shift is capped at ``SHIFT_CAP`` l0 per step. The velocity is not
corrected to the new position (a first-order term, u . grad u dr, left out). Particles move, no
momentum is exchanged: the ledger and the momentum are those of the step without it.
"""
from dataclasses import dataclass

import taichi as ti

from tmps.effects.base import Effect, InStepRuntime, Parameter, carried_by
from tmps.kinds import Kind
from tmps.weights import w

FLUID = int(Kind.FLUID)
SHIFT_CAP = 0.1  # the largest shift in one step, in l0


@dataclass(frozen=True)
class ParticleShifting(Effect):
    name = "particle_shifting"
    step_order = 85  # before the bodies' viscous reaction at r^n (90)
    parameters = (
        Parameter("particle_shifting", bool, False, "water particles shifted down the concentration gradient (Lind "
                  "et al. 2012)"),
        Parameter("shifting_coefficient", float, 2.0, "the shifting's A in D = A l0 |u| dt", field="coefficient", low=0,
                  high=20, open_low=True),
        Parameter("shifting_surface", float, 0.95, "below this n / n0 a particle is at the free surface and shifts "
                  "only along it", field="surface", low=0.5, high=1.0),
    )
    coefficient: float = 2.0
    surface: float = 0.95


@carried_by(ParticleShifting)
@ti.data_oriented
class ParticleShiftingRuntime(InStepRuntime):

    def __init__(self, record, solver):
        super().__init__(record, solver)
        ph = solver.physics
        self.re = ph.re
        self.diffusion = float(record.coefficient * ph.l0)  # times |u| dt
        self.surface_n = float(record.surface * ph.n0)
        self.cap = float(SHIFT_CAP * ph.l0)
        self.grad_coeff = solver.grad_coeff
        self.shift = ti.Vector.field(2, float, shape=solver.state.capacity)

    @ti.func
    def _term(self, i, j, rij, r, inv_r):
        return 2.0 * w(r, inv_r, self.re) * inv_r * inv_r * rij

    @ti.func
    def _shift_loops(self, lists: ti.template()):
        dt = self.solver.dt_field[None]
        for i in range(self.solver.state.n_live[None]):
            d = ti.math.vec2(0.0)
            if self.particles[i].kind == FLUID:
                grad = self.grad_coeff * self.solver.grid.neighbour_sum_without_dummies(
                    lists, self.particles, i, self._term, ti.math.vec2(0.0))
                d = -self.diffusion * self.particles[i].v.norm() * dt * grad
                if self.particles[i].n < self.surface_n and grad.norm() > 0.0:
                    normal = -grad.normalized()
                    d -= d.dot(normal) * normal
                if d.norm() > self.cap:
                    d *= self.cap / d.norm()
            self.shift[i] = d
        for i in range(self.solver.state.n_live[None]):
            self.particles[i].x += self.shift[i]

    # the one-launch step's hook (tmps/solver.py)
    @ti.func
    def viscous_loops(self, lists: ti.template()):
        self._shift_loops(lists)

    @ti.kernel
    def _shift_kernel(self, lists: ti.template()):
        self._shift_loops(lists)

    def before_predict(self) -> None:
        if not self.solver.one_launch_due():  # else the one-launch step runs viscous_loops
            self._shift_kernel(self.solver.grid.lists)
