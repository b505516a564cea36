"""The time-step guard: after every step, the limits of an explicit weakly compressible particle
method from the step's largest fluid speed and acceleration, computed on the device.

    acoustic Courant   dt <= 0.3 l0 / c            (the paper's c dt / l0 is 0.3)
    flow Courant       dt <= 0.2 l0 / |u|max
    viscous            dt <= 0.125 l0^2 / nu
    body force         dt <= 0.25 sqrt(l0 / |a|max)

``adapt`` sets the next step's dt to the smallest limit within [dt / 100, dt] of the scene and
stops the run if even dt / 100 breaks a limit; ``stop`` ends the run as soon as the scene's dt
breaks one. The device keeps each step's dt in a log that the host reads when it needs the time
(``Solver.time``), so the host reads nothing per step; ``check`` reads the guard's verdict (every
step with ``stop``, every DIAGNOSTIC_STEPS steps with ``adapt``).
"""
from dataclasses import dataclass
import math

import numpy as np
import taichi as ti

from tmps.effects.base import Effect, EffectRuntime, Parameter, carried_by
from tmps.errors import StopSimulation, require

COEFFICIENTS = {"acoustic": 0.3, "flow": 0.2, "viscous": 0.125, "body_force": 0.25}
LIMITS = tuple(COEFFICIENTS)
LOWEST = 0.01  # adapt never goes below this fraction of the scene's dt
SLACK = 1e-9  # relative: the scene's own dt at a limit passes
LOG_STEPS = 4096  # steps of dt the device keeps before the host must read them
HUGE = 1e30  # an absent limit


def limits(physics, speed: float, acceleration: float) -> dict:
    """The four limits on the host, for reports and tests."""
    l0, c = physics.l0, physics.c
    k = COEFFICIENTS
    return {
        "acoustic": k["acoustic"] * l0 / c,
        "flow": k["flow"] * l0 / speed if speed > 0 else math.inf,
        "viscous": k["viscous"] * l0**2 / physics.nu if physics.nu > 0 else math.inf,
        "body_force": k["body_force"] * math.sqrt(l0 / acceleration) if acceleration > 0 else math.inf,
    }


@dataclass(frozen=True)
class TimeStepGuard(Effect):
    name = "time_step_guard"
    step_order = 40
    parameters = (Parameter("time_step_guard", str, "off", "the time-step guard: off, adapt (dt within [dt/100, dt]) "
                            "or stop", choices=("off", "adapt", "stop")),)
    mode: str = "adapt"  # "adapt" or "stop"

    def __post_init__(self):
        require(self.mode in ("adapt", "stop"), "time_step_guard", self.mode, "choose off, adapt or stop")

    @classmethod
    def from_params(cls, p):
        return None if p.time_step_guard == "off" else cls(mode=p.time_step_guard)


@carried_by(TimeStepGuard)
@ti.data_oriented
class TimeStepGuardRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        ph = solver.physics
        self.adapt = record.mode == "adapt"
        self.dt_scene = float(ph.dt)
        self.l0, self.c, self.nu = float(ph.l0), float(ph.c), float(ph.nu)
        self.g = (float(ph.g_x), -float(ph.g))
        k = COEFFICIENTS  # the parts of the limits known before the run
        self.acoustic = k["acoustic"] * self.l0 / self.c
        self.flow_l0 = k["flow"] * self.l0
        self.viscous = k["viscous"] * self.l0**2 / self.nu if self.nu > 0 else HUGE
        self.body_force = k["body_force"]
        self.extremes = ti.field(float, shape=2)  # max fluid speed and acceleration of this step
        self.log = ti.field(float, shape=LOG_STEPS)  # dt of each step since the host last read
        self.logged = ti.field(ti.i32, shape=())
        self.adapted = ti.field(ti.i32, shape=())  # steps run below the scene's dt
        self.dt_min = ti.field(float, shape=())
        self.steps = ti.field(ti.i32, shape=())  # steps the guard has seen
        self.failure = ti.field(float, shape=6)  # failed?, step, limit index, allowed dt, speed, acceleration

    def start(self) -> None:
        """Before the first step only the sound speed, viscosity and gravity are known."""
        self.dt_min[None] = self.dt_scene
        self._start(math.hypot(*self.g))

    @ti.kernel
    def _start(self, acceleration: float):
        self._decide(0.0, acceleration)

    @ti.func
    def _limit(self, speed, acceleration):
        """The smallest of the four limits and its index in LIMITS."""
        found = ti.Vector([self.acoustic,
                           ti.select(speed > 0.0, self.flow_l0 / ti.max(speed, 1e-30), HUGE),
                           self.viscous,
                           ti.select(acceleration > 0.0, self.body_force * ti.sqrt(self.l0 / ti.max(acceleration, 1e-30)),
                                     HUGE)])
        best, which = found[0], 0
        for m in ti.static(range(1, 4)):
            if found[m] < best:
                best, which = found[m], m
        return best, which

    @ti.func
    def _decide(self, speed, acceleration):
        allowed, which = self._limit(speed, acceleration)
        broken = 0
        if ti.static(self.adapt):
            broken = ti.cast(allowed < LOWEST * self.dt_scene, ti.i32)
            dt = ti.min(self.dt_scene, allowed)
            self.solver.dt_field[None] = dt
            if dt < self.dt_scene:
                self.adapted[None] += 1
            self.dt_min[None] = ti.min(self.dt_min[None], dt)
        else:
            broken = ti.cast(self.dt_scene > allowed * (1.0 + SLACK), ti.i32)
        if broken != 0 and self.failure[0] == 0.0:
            self.failure[0] = 1.0
            self.failure[1] = ti.cast(self.steps[None], float)
            self.failure[2] = ti.cast(which, float)
            self.failure[3] = allowed
            self.failure[4] = speed
            self.failure[5] = acceleration

    @ti.func
    def corrected_particle(self, i, pressure_acceleration):
        ti.atomic_max(self.extremes[0], self.particles[i].v.norm())
        ti.atomic_max(self.extremes[1], (pressure_acceleration - ti.math.vec2(self.g)).norm())

    @ti.func
    def end_of_step(self):
        self.log[ti.min(self.logged[None], LOG_STEPS - 1)] = self.solver.dt_field[None]
        self.logged[None] += 1
        self.steps[None] += 1
        self._decide(self.extremes[0], self.extremes[1])
        self.extremes[0] = 0.0
        self.extremes[1] = 0.0

    # ---- host side ----

    def drain_log(self) -> np.ndarray:
        """The dt of each step since the last call, in order."""
        count = int(self.logged[None])
        if count > LOG_STEPS:
            raise RuntimeError(f"the time-step log overflowed ({count} > {LOG_STEPS} steps unread)")
        self.logged[None] = 0
        return self.log.to_numpy()[:count] if count else np.zeros(0)

    def check(self, sim) -> None:
        """Stop the run if the guard's verdict was a broken limit."""
        failed, step, which, allowed, speed, acceleration = (float(v) for v in self.failure.to_numpy())
        if not failed:
            return
        name, solver = LIMITS[int(which)], self.solver
        where = {"step": int(step), "time_s": solver.time, "limit": name, "dt_allowed_s": allowed,
                 "max_speed_m_per_s": speed, "max_acceleration_m_per_s2": acceleration}
        if self.adapt:
            raise StopSimulation(f"time step: the {name} limit {allowed:.3g} s is below dt / 100 at step "
                                 f"{int(step)} (t = {solver.time:.5f} s)", where)
        raise StopSimulation(f"time step: dt = {self.dt_scene:.3g} s breaks the {name} limit {allowed:.3g} s at step "
                             f"{int(step)} (t = {solver.time:.5f} s; |u|max = {speed:.3g} m/s, "
                             f"|a|max = {acceleration:.3g} m/s^2)", where)

    def export_state(self) -> dict:
        return {"extremes": self.extremes.to_numpy(), "adapted": np.array(self.adapted[None]),
                "dt_min": np.array(self.dt_min[None]), "steps": np.array(self.steps[None]),
                "failure": self.failure.to_numpy()}

    def import_state(self, data: dict) -> None:
        self.extremes.from_numpy(data["extremes"].astype(self.extremes.to_numpy().dtype))
        self.failure.from_numpy(data["failure"].astype(self.failure.to_numpy().dtype))
        self.adapted[None], self.steps[None] = int(data["adapted"]), int(data["steps"])
        self.dt_min[None] = float(data["dt_min"])

    def figures(self) -> dict:
        return {"time_step_guard": self.record.mode, "dt_min_used_s": float(self.dt_min[None]),
                "adapted_steps": int(self.adapted[None])}
