"""The pressure gradient relative to the local minimum: still water that carries no load.

The paper's gradient (3) sums, over each pair, (P_i + P_j) r_ij w / |r_ij|^2. Each pair pushes
apart with the whole of its pressure, so a particle displaced from the centre of its neighbours is
pushed back with a stiffness proportional to P itself: 2 P_i sum_j r_ij w / |r_ij|^2 vanishes on the
lattice and grows with any departure from it. The water then holds its lattice like a solid whose
strength grows with depth (100-250 Pa at 8 cm, docs/bodies.md): a box heavier than the water hovers,
a block on the bed rests on a film of water.

With ``pressure_gradient=local_minimum`` each water particle's gradient is instead the form of
Koshizuka & Oka (1996, Nucl. Sci. Eng. 123, eq. 13), the original MPS gradient:

    <grad P>_i = d / n0 sum_j (P_j - P^_i) r_ij w(|r_ij|) / |r_ij|^2,   P^_i = min(P_i, min_j P_j)

over the same pairs as (3) (water and walls within r_e, dummies not summed; P^_i over them). The
same operator gives the same gradient of a smooth field (both differ from sum (P_j - P_i) ... by a
multiple of sum_j r_ij w / |r_ij|^2, which vanishes on the lattice), but the stiffness that holds
the lattice is now (P_i - P^_i), the pressure's variation within r_e (about rho g r_e, 100 Pa at
l0 = 5 mm), not P_i: it no longer grows with depth, and every pair still repels (P_j - P^_i >= 0),
so the particles do not clump.

Momentum: the pair terms are no longer equal and opposite ((P_j - P^_i) is not (P_i - P^_j)), so
the water's own momentum is conserved only as far as the gradient is consistent. The water's pairs
with a rigid body are taken from the body's side as the water's terms (tmps/effects/bodies.py
sums the negatives of the water's terms from its particles, so what the water gains the body
loses) only where the pair form is kept; with this form a body's pressure force is its surface
pressure instead, extrapolated from the water (Adami, Hu & Adams 2012), as the passively moving
solid of Koshizuka, Nobe & Oka (1998) takes it from the pressure field rather than from pairs.
"""
from dataclasses import dataclass

import taichi as ti

from tmps.effects.base import Effect, InStepRuntime, Parameter, carried_by
from tmps.kinds import Kind

FLUID, INFLOW = int(Kind.FLUID), int(Kind.INFLOW)
FORMS = ("pairs", "local_minimum", "hydrostatic_reference")


@dataclass(frozen=True)
class LocalMinimumGradient(Effect):
    name = "local_minimum_gradient"
    sets_pressure_pairs = True
    step_order = 80  # after every effect that sets the pressure (smoothing: 70), before the bodies' reaction (90)
    parameters = (Parameter("pressure_gradient", str, "pairs", "the pressure gradient: pairs (eq. 3, P_i + P_j), "
                            "local_minimum (P_j - min P, Koshizuka & Oka 1996) or hydrostatic_reference (eq. 3 about "
                            "the local hydrostatic pressure: tmps/effects/hydrostatic_reference.py)", choices=FORMS),)

    @classmethod
    def from_params(cls, p):
        return cls() if p.pressure_gradient == "local_minimum" else None


@carried_by(LocalMinimumGradient)
@ti.data_oriented
class LocalMinimumGradientRuntime(InStepRuntime):

    def __init__(self, record, solver):
        super().__init__(record, solver)
        self.p_min = ti.field(float, shape=solver.state.capacity)  # P^_i of each water particle

    @ti.func
    def _pressure(self, j):
        return self.particles[j].p

    @ti.func
    def pressure_pair(self, i, j):
        """The scalar of pair (i, j) in place of (3)'s P_i + P_j, for water particle i."""
        return self.particles[j].p - self.p_min[i]

    @ti.func
    def _least_loops(self, lists: ti.template(), go):
        for i in range(ti.select(go, self.solver.state.n_live[None], 0)):
            kind = self.particles[i].kind
            if kind == FLUID or kind == INFLOW:
                self.p_min[i] = self.solver.grid.neighbour_min_without_dummies(lists, self.particles, i, self._pressure,
                                                                               self.particles[i].p)

    # the one-launch step's hook (tmps/solver.py)
    @ti.func
    def pressure_loops(self, lists: ti.template(), go):
        self._least_loops(lists, go)

    @ti.kernel
    def _least(self, lists: ti.template()):
        self._least_loops(lists, True)

    def after_pressure(self) -> None:
        self._least(self.solver.grid.lists)
