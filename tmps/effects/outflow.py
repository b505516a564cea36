"""Outflow: fluid past an outlet line is removed (counted in the ledger) and its slot reused."""
from dataclasses import dataclass

import taichi as ti

from tmps.effects.base import Effect, EffectRuntime, carried_by
from tmps.kinds import Kind

FLUID = int(Kind.FLUID)


@dataclass(frozen=True)
class Outflow(Effect):
    """Fluid particles with x > ``x_out`` are removed."""

    name = "outflow"
    x_out: float


@carried_by(Outflow)
@ti.data_oriented
class OutflowRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        self.x_out = float(record.x_out)

    @ti.func
    def predict_particle(self, i, kind, dt):
        if kind == FLUID and self.particles[i].x.x > self.x_out:
            self.solver.vacate(i)
