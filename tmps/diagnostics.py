"""Diagnostics and blow-up detection, on in every run.

Every ``DIAGNOSTIC_STEPS`` steps the live particles are checked: a non-finite position or velocity,
a fluid particle faster than the sound speed (weak compressibility needs Mach << 1), or a fluid
particle inside a solid (past the centre line of its wall particles) stops the run with a message
naming the step, the time, the particle and the place. The state of the last check that passed is
kept on the host, so that the run can write it as a checkpoint.
"""
import math

import numpy as np

from tmps.errors import StopSimulation
from tmps.geometry import first_inside
from tmps.kinds import Kind

DIAGNOSTIC_STEPS = 20


def squared_speeds(v: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", v, v)


class Diagnostics:
    def __init__(self, physics):
        self.physics = physics
        self.max_speed = 0.0
        self.last_speeds = (None, None)  # the water's largest and mean speed at the last check
        self.min_n_ratio = math.inf
        self.max_n_ratio = 0.0
        self.speed_limit = physics.c
        self.last_good = None  # solver state at the last check that passed

    def __getstate__(self):  # checkpoints keep the extremes, not the saved state
        return {**self.__dict__, "last_good": None}

    def problem(self, snap, solids, speed2=None):
        """The first thing wrong with this snapshot, or None. ``speed2``: |u|^2 of every particle,
        if the caller has it."""
        x, v, kind = snap["x"], snap["v"], snap["kind"]
        if not (np.isfinite(x).all() and np.isfinite(v).all()):
            bad = ~(np.isfinite(x).all(axis=1) & np.isfinite(v).all(axis=1))
            return "non-finite position or velocity", np.flatnonzero(bad)
        fluid = kind == Kind.FLUID
        speed2 = squared_speeds(v) if speed2 is None else speed2
        fast = fluid & (speed2 > self.speed_limit ** 2)
        if fast.any():
            return f"speed above the sound speed c = {self.speed_limit:.3g} m/s", np.flatnonzero(fast)
        columns = np.asfortranarray(x)  # each coordinate contiguous for Box.contains
        found = first_inside(solids, columns, fluid, 0.5 * self.physics.l0)
        if found is not None:
            box, ids = found
            return f"fluid inside the solid [{box.x0:.4g}, {box.x1:.4g}] x [{box.y0:.4g}, {box.y1:.4g}] m", ids
        return None

    def __call__(self, sim):
        solver, snap = sim.solver, sim.snapshot()
        speed2 = squared_speeds(snap["v"])
        found = self.problem(snap, sim.solids, speed2)
        if found is not None:
            reason, where = found
            k = where[0]
            pid, (px, py) = int(snap["id"][k]), snap["x"][k]
            speed = float(np.linalg.norm(snap["v"][k]))
            details = {"step": solver.steps, "time_s": solver.time, "reason": reason, "particle_id": pid,
                       "particle_kind": Kind(int(snap["kind"][k])).name, "x_m": float(px), "y_m": float(py),
                       "speed_m_per_s": speed, "particles_affected": int(len(where)),
                       "last_good_step": None if self.last_good is None else int(self.last_good.counters["steps"])}
            raise StopSimulation(f"blow-up at step {solver.steps} (t = {solver.time:.5f} s): {reason}; particle "
                                 f"{pid} at x = {px:.4g} m, y = {py:.4g} m, |u| = {speed:.3g} m/s"
                                 f" ({len(where)} particles)", details)
        fluid = snap["kind"] == Kind.FLUID
        if fluid.any() and solver.steps > 0:
            speeds = np.sqrt(speed2[fluid])  # in the snapshot's precision
            self.last_speeds = (float(speeds.max()), float(speeds.mean()))
            self.max_speed = max(self.max_speed, self.last_speeds[0])
            ratio = snap["n"][fluid] / solver.n0
            self.min_n_ratio = min(self.min_n_ratio, float(ratio.min()))
            self.max_n_ratio = max(self.max_n_ratio, float(ratio.max()))
        self.last_good = solver.give_state(particles=snap)

    def finish(self, sim) -> dict:
        ph = self.physics
        return {"max_speed_m_per_s": self.max_speed,
                "last_max_speed_m_per_s": self.last_speeds[0], "last_mean_speed_m_per_s": self.last_speeds[1],
                "max_courant_flow": self.max_speed * ph.dt / ph.l0,
                "courant_acoustic": ph.courant_acoustic,
                "min_n_over_n0": self.min_n_ratio if math.isfinite(self.min_n_ratio) else None,
                "max_n_over_n0": self.max_n_ratio}
