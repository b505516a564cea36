"""Inflow: particles with a prescribed velocity enter through an inlet.

The inflow zone [x_start, x_end] is ``columns`` lattice columns long. Its INFLOW particles move with
the prescribed velocity and take part in number density, pressure and viscosity like a moving wall;
one that passes x_end becomes FLUID. A new column enters at x_start each time the inflow has moved
one l0, so that the volume delivered is exactly rows l0 velocity t (to one column). Fluid that
flows back into the zone leaves through the inlet (counted as removed in the ledger).
"""
from dataclasses import dataclass
import math

import numpy as np
import taichi as ti

from tmps.effects.base import Effect, EffectRuntime, carried_by
from tmps.errors import require
from tmps.kinds import Kind

FLUID, INFLOW = int(Kind.FLUID), int(Kind.INFLOW)


@dataclass(frozen=True)
class Inflow(Effect):
    """An inlet of INFLOW particles moving at ``velocity`` along +x, ``depth`` deep on a bed at ``bed``."""

    name = "inflow"
    x_end: float  # the inlet section [m]
    bed: float  # bed elevation under the inlet [m]
    depth: float  # [m]
    velocity: float  # [m/s]
    l0: float
    columns: int = 4

    def __post_init__(self):
        require(self.depth > 0, "h_in", self.depth, "inflow depth must be > 0 m")
        require(self.velocity > 0, "v_in", self.velocity, "inflow velocity must be > 0 m/s")
        require(self.depth >= self.l0, "h_in", self.depth, f"inflow depth must be at least l0 = {self.l0} m")
        require(self.columns >= 3, "inflow columns", self.columns, "must be >= 3 (the zone must be wider than r_e)")

    @property
    def x_start(self) -> float:
        return self.x_end - self.columns * self.l0

    @property
    def rows(self) -> int:
        return int(round(self.depth / self.l0))

    @property
    def discharge(self) -> float:
        """Unit-width discharge delivered [m^2/s]: rows * l0 * velocity."""
        return self.rows * self.l0 * self.velocity


@carried_by(Inflow)
@ti.data_oriented
class InflowRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        self.x_inlet, self.x_start = float(record.x_end), float(record.x_start)
        self.y_zone = (float(record.bed), float(record.bed + (record.rows + 1) * record.l0))
        self.columns = 0  # columns appended so far

    @ti.func
    def predict_particle(self, i, kind, dt):
        if kind == INFLOW:
            self.particles[i].x += dt * self.particles[i].v
            if self.particles[i].x.x > self.x_inlet:
                self.particles[i].kind = FLUID
        elif kind == FLUID and self.particles[i].kind == FLUID:
            x = self.particles[i].x
            if self.x_start <= x.x < self.x_inlet and self.y_zone[0] <= x.y < self.y_zone[1]:
                self.solver.vacate(i)

    def _columns_due(self) -> tuple:
        """(columns the inflow has moved at the end of this step, the distance it has moved) [-, m]."""
        travelled = self.record.velocity * self.solver.time_after_step()
        return math.floor(travelled / self.record.l0 + 1e-9), travelled

    def after_predict_due(self) -> bool:
        return self.columns < self._columns_due()[0]

    def after_predict(self) -> None:
        """Append a column of INFLOW particles at the upstream end each time the inflow has moved l0."""
        inflow, l0 = self.record, self.record.l0
        due, travelled = self._columns_due()
        while self.columns < due:
            self.columns += 1
            x = inflow.x_start + 0.5 * l0 + (travelled - self.columns * l0)
            y = inflow.bed + (np.arange(inflow.rows) + 0.5) * l0
            positions = np.stack([np.full(inflow.rows, x), y], axis=1)
            velocities = np.tile([inflow.velocity, 0.0], (inflow.rows, 1))
            self.solver.append(positions, velocities, np.full(inflow.rows, INFLOW))

    def export_state(self) -> dict:
        return {"columns": np.array(self.columns)}

    def import_state(self, data: dict) -> None:
        self.columns = int(data["columns"])

    def figures(self) -> dict:
        return {"inflow_columns": self.columns, "inflow_discharge_m2s": self.record.discharge}
