"""The time-step guard (Effect.TIME_STEP_GUARD): after every step, the limits of an explicit
weakly compressible particle method from the step's largest speed and acceleration.

    acoustic Courant   dt <= 0.3 l0 / c            (the paper's c dt / l0 is 0.3)
    flow Courant       dt <= 0.2 l0 / |u|max
    viscous            dt <= 0.125 l0^2 / nu
    body force         dt <= 0.25 sqrt(l0 / |a|max)

``adapt`` sets the next step's dt to the smallest limit within [dt / 100, dt] of the scene and
stops if even dt / 100 breaks a limit; ``stop`` ends the run as soon as the scene's dt breaks one.
"""
import math

from tmps.simulation import StopSimulation

COEFFICIENTS = {"acoustic": 0.3, "flow": 0.2, "viscous": 0.125, "body_force": 0.25}
LOWEST = 0.01  # adapt never goes below this fraction of the scene's dt
SLACK = 1e-9  # relative: the scene's own dt at a limit passes


def limits(physics, speed: float, acceleration: float) -> dict:
    l0, c = physics.l0, physics.c
    k = COEFFICIENTS
    return {
        "acoustic": k["acoustic"] * l0 / c,
        "flow": k["flow"] * l0 / speed if speed > 0 else math.inf,
        "viscous": k["viscous"] * l0**2 / physics.nu if physics.nu > 0 else math.inf,
        "body_force": k["body_force"] * math.sqrt(l0 / acceleration) if acceleration > 0 else math.inf,
    }


class TimeStepGuard:
    """A callback for every step; records the smallest dt it used."""

    def __init__(self, physics, mode: str):
        self.physics, self.mode = physics, mode
        self.dt_min_used = physics.dt
        self.adapted_steps = 0

    def __call__(self, sim):
        solver = sim.solver
        # before the first step only the sound speed, viscosity and gravity are known
        speed, acceleration = solver.step_extremes() if solver.steps else (0.0, math.hypot(self.physics.g, self.physics.g_x))
        found = limits(self.physics, speed, acceleration)
        name = min(found, key=found.get)
        allowed = found[name]
        dt = self.physics.dt
        where = {"step": solver.steps, "time_s": solver.time, "limit": name, "dt_allowed_s": allowed,
                 "max_speed_m_per_s": speed, "max_acceleration_m_per_s2": acceleration}
        if self.mode == "stop":
            if dt > allowed * (1 + SLACK):
                raise StopSimulation(f"time step: dt = {dt:.3g} s breaks the {name} limit {allowed:.3g} s at step "
                                     f"{solver.steps} (t = {solver.time:.5f} s; |u|max = {speed:.3g} m/s, "
                                     f"|a|max = {acceleration:.3g} m/s^2)", where)
            return
        if allowed < LOWEST * dt:
            raise StopSimulation(f"time step: the {name} limit {allowed:.3g} s is below dt / 100 at step "
                                 f"{solver.steps} (t = {solver.time:.5f} s)", where)
        solver.dt = min(dt, allowed)
        if solver.dt < dt:
            self.adapted_steps += 1
        self.dt_min_used = min(self.dt_min_used, solver.dt)

    def figures(self) -> dict:
        return {"time_step_guard": self.mode, "dt_min_used_s": self.dt_min_used, "adapted_steps": self.adapted_steps}
