"""Inflow: particles with a prescribed velocity enter through an inlet.

The inflow zone [x_start, x_end] is ``columns`` lattice columns long. Its INFLOW particles move with
the prescribed velocity of their row and take part in number density, pressure and viscosity like
a moving wall; one that passes x_end becomes FLUID. Each row enters on its own: a new particle at
x_start each time that row has moved one l0, so that the volume delivered is exactly l0 (u_1 + ...
+ u_rows) t (to one particle per row). Fluid that flows back into the zone leaves through the inlet
(counted as removed in the ledger).

The rows' velocities u_j, at heights y_j = (j + 1/2) l0 above the bed, follow ``profile``:

- ``uniform``: u_j = velocity (a plug, as a sluice delivers it);
- ``power``: u_j = C (y_j / depth)^exponent, the 1/7 law of a developed turbulent flow by default
  (Chen 1991, J. Hydraul. Eng. 117(1), power-law profiles of open-channel flow);
- ``log``: u_j = (u_* / kappa) ln(y_j / y_r) with y_r = roughness / 30, the log law over a bed of
  Nikuradse roughness ``roughness`` (Nezu & Nakagawa 1993, Turbulence in Open-Channel Flows, ch. 4);
  kappa = 0.41.

For ``power`` and ``log`` the constant (C, or u_* for the log law) is the one that makes the rows'
mean exactly ``velocity``, so that every profile delivers the discharge rows l0 velocity: u_* is
then the friction velocity of that discharge over that roughness.
"""
from dataclasses import dataclass

import numpy as np
import taichi as ti

from tmps.effects.base import Effect, EffectRuntime, carried_by
from tmps.errors import require
from tmps.kinds import Kind

FLUID, INFLOW = int(Kind.FLUID), int(Kind.INFLOW)
PROFILES = ("uniform", "power", "log")
KARMAN = 0.41  # von Karman's constant of the log law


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
    profile: str = "uniform"  # the rows' velocities: uniform, power or log (see the module's text)
    exponent: float = 1.0 / 7.0  # of the power law [-]
    roughness: float = 0.001  # Nikuradse roughness of the log law [m]

    def __post_init__(self):
        require(self.depth > 0, "h_in", self.depth, "inflow depth must be > 0 m")
        require(self.velocity > 0, "v_in", self.velocity, "inflow velocity must be > 0 m/s")
        require(self.depth >= self.l0, "h_in", self.depth, f"inflow depth must be at least l0 = {self.l0} m")
        require(self.columns >= 3, "inflow columns", self.columns, "must be >= 3 (the zone must be wider than r_e)")
        require(self.profile in PROFILES, "inflow_profile", self.profile, f"choose one of {', '.join(PROFILES)}")
        if self.profile == "power":
            require(0 < self.exponent <= 1, "profile_exponent", self.exponent, "the power law's exponent must be in (0, 1]")
        if self.profile == "log":
            require(0 < self.roughness < 30 * 0.5 * self.l0, "bed_roughness", self.roughness,
                    f"the log law's roughness must be in (0, 15 l0 = {15 * self.l0:.4g}) m, so that u > 0 in the lowest row")

    @property
    def x_start(self) -> float:
        return self.x_end - self.columns * self.l0

    @property
    def rows(self) -> int:
        return int(round(self.depth / self.l0))

    @property
    def row_heights(self) -> np.ndarray:
        """Each row's height above the bed, y_j = (j + 1/2) l0 [m]."""
        return (np.arange(self.rows) + 0.5) * self.l0

    @property
    def row_velocities(self) -> np.ndarray:
        """Each row's velocity u_j [m/s], bottom row first; their mean is ``velocity``."""
        y, h = self.row_heights, self.rows * self.l0
        if self.profile == "uniform":
            return np.full(self.rows, self.velocity)
        shape = (y / h) ** self.exponent if self.profile == "power" else np.log(30.0 * y / self.roughness)
        return self.velocity * shape / shape.mean()

    @property
    def friction_velocity(self) -> float:
        """u_* of the log law [m/s] (None for the other profiles)."""
        if self.profile != "log":
            return None
        return KARMAN * self.velocity / float(np.log(30.0 * self.row_heights / self.roughness).mean())

    @property
    def discharge(self) -> float:
        """Unit-width discharge delivered [m^2/s]: rows * l0 * velocity (the rows' mean is velocity)."""
        return self.rows * self.l0 * self.velocity


@carried_by(Inflow)
@ti.data_oriented
class InflowRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        self.x_inlet, self.x_start = float(record.x_end), float(record.x_start)
        self.y_zone = (float(record.bed), float(record.bed + (record.rows + 1) * record.l0))
        self.speeds = record.row_velocities  # each row's velocity [m/s]
        self.columns = np.zeros(record.rows, np.int64)  # particles each row has appended so far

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

    def _due(self) -> tuple:
        """(particles each row has moved at the end of this step, the distance each has moved) [-, m]."""
        travelled = self.speeds * self.solver.time_after_step()
        return np.floor(travelled / self.record.l0 + 1e-9).astype(np.int64), travelled

    def after_predict_due(self) -> bool:
        return bool(np.any(self.columns < self._due()[0]))

    def after_predict(self) -> None:
        """Append an INFLOW particle at the upstream end of each row each time that row has moved l0,
        a column at a time (the rows due at the same count together, bottom row first)."""
        inflow, l0 = self.record, self.record.l0
        due, travelled = self._due()
        heights = inflow.bed + inflow.row_heights
        while np.any(self.columns < due):
            k = int(self.columns[self.columns < due].min()) + 1  # the next count, in the order the rows reach it
            rows = np.flatnonzero((self.columns < due) & (self.columns + 1 == k))
            self.columns[rows] = k
            x = inflow.x_start + 0.5 * l0 + (travelled[rows] - k * l0)
            positions = np.stack([x, heights[rows]], axis=1)
            velocities = np.stack([self.speeds[rows], np.zeros(len(rows))], axis=1)
            self.solver.append(positions, velocities, np.full(len(rows), INFLOW))

    def export_state(self) -> dict:
        return {"columns": self.columns.copy()}

    def import_state(self, data: dict) -> None:
        self.columns = np.broadcast_to(np.asarray(data["columns"], np.int64), (self.record.rows,)).copy()

    def figures(self) -> dict:
        out = {"inflow_columns": int(self.columns.min()), "inflow_discharge_m2s": self.record.discharge,
               "inflow_profile": self.record.profile}
        if self.record.profile != "uniform":
            out["inflow_row_velocities_m_per_s"] = [float(u) for u in self.speeds]
            if self.record.profile == "log":
                out["inflow_friction_velocity_m_per_s"] = self.record.friction_velocity
        return out
