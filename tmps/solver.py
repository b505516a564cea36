"""The E-MPS solver (Oochi, Koshizuka & Sakai 2010), equations as numbered in the source paper.

One step:
  1. u* = u^n + dt (nu <lap u> + g),  r* = r^n + dt u*          eq. (2) explicit part, (4)
  2. bin at r*; number density n* (10); pressure P (9)
  3. <grad P> (3)
  4. u^{n+1} = u* - dt / rho0 <grad P>,  r^{n+1} = r* + dt (u^{n+1} - u*)

Inflow and outflow act between stages 1 and 2: inflow particles move at their prescribed velocity
and turn FLUID past the inlet, fluid past the outlet is removed, and new inflow columns are
appended, all before the binning at r*. With Effect.PERIODIC the domain's x-extent is one period
(the neighbour grid wraps positions and pairs, see neighbours.py). Effects the scene does not name
are neither compiled (``ti.static`` switches) nor launched. The body force is (g_x, -g).

Particle ledger (water = FLUID and INFLOW particles): created = present + removed + left_domain,
exactly, at every step.
"""
import math

import numpy as np
import taichi as ti

from tmps.effects import Effect
from tmps.kinds import Kind
from tmps.neighbours import NeighbourGrid
from tmps.runtime import serialize_light_loops
from tmps.state import ParticleState
from tmps.weights import lattice_constants, w, w_grad

DIM = 2
SKIN_OVER_L0 = 0.02  # neighbour-cell margin (see neighbours.py), in units of l0

FLUID, WALL, DUMMY, INFLOW, VACANT = (int(k) for k in (Kind.FLUID, Kind.WALL, Kind.DUMMY, Kind.INFLOW,
                                                       Kind.VACANT))


class CapacityError(RuntimeError):
    """More particles than the solver's fixed capacity."""


@ti.data_oriented
class Solver:
    def __init__(self, scene, capacity: int = None):
        ph = scene.physics
        self.physics = ph
        self.effects = frozenset(scene.effects)
        self.viscosity = Effect.VISCOSITY in self.effects
        self.gravity = Effect.GRAVITY in self.effects
        self.constants = lattice_constants(ph.l0, ph.re, DIM)
        self.n0 = self.constants["n0"]
        self.re = ph.re
        # derived constants of the operators, computed once on the host
        self.grad_coeff = DIM / self.constants["n0_grad"]  # eq. (3)
        self.lap_coeff = 2.0 * DIM / (self.constants["lambda0"] * self.n0)  # eq. (4)
        self.c2 = ph.c * ph.c  # eq. (9)
        self.rho0 = ph.rho
        self.nu = ph.nu
        self.g = (ph.g_x, -ph.g)
        self.serial = serialize_light_loops()  # O(1)-per-particle loops
        self.inflow = scene.inflow if Effect.INFLOW in self.effects else None
        self.outflow = scene.outflow if Effect.OUTFLOW in self.effects else None
        self.has_inflow, self.has_outflow = self.inflow is not None, self.outflow is not None  # for ti.static
        self.collision = Effect.COLLISION in self.effects
        self.guard = Effect.TIME_STEP_GUARD in self.effects
        p = scene.params
        self.collision_r = p.collision_distance * ph.l0
        self.restitution = p.restitution
        self.x_inlet = self.inflow.x_end if self.inflow else 0.0
        self.x_inflow_start = self.inflow.x_start if self.inflow else 0.0
        self.y_inflow = (self.inflow.bed, self.inflow.bed + (self.inflow.rows + 1) * ph.l0) if self.inflow else (0.0, 0.0)
        self.x_outlet = self.outflow.x_out if self.outflow else 0.0

        capacity = capacity or scene.capacity or len(scene.particles)
        # all fields together, before any kernel runs
        self.state = ParticleState(capacity)
        # The correction (stage 4) moves particles by dt^2 |grad P| / rho0, far less than this skin,
        # so the cells binned at r* still hold every pair of r^{n+1} for the next step's Laplacian.
        self.grid = NeighbourGrid(scene.domain, ph.re, capacity, skin=SKIN_OVER_L0 * ph.l0,
                                  periodic_x=Effect.PERIODIC in self.effects)
        self.max_shift = ti.field(float, shape=())  # largest correction move since the last bin
        self.acc = ti.Vector.field(DIM, float, shape=capacity)  # per-particle sum of a stage
        self.n_removed = ti.field(ti.i32, shape=())  # water removed by outflow or remove_fluid_near
        if self.guard:
            self.step_max = ti.field(float, shape=2)  # max fluid speed and acceleration of the last step
        if self.collision:
            self.collision_shift = ti.field(float, shape=())

        self.state.load(scene.particles)
        self.particles = self.state.particles
        self.time = 0.0
        self.steps = 0
        self.dt = ph.dt  # the time step of the next step; a time-step guard may lower it
        # number density and pressure of the initial state (eqs. 10, 9), so that t = 0 has them too
        self.grid.bin(self.state)
        self._density_and_pressure()
        self._binned_at_step = -1
        water = (scene.particles.kinds == Kind.FLUID) | (scene.particles.kinds == Kind.INFLOW)
        self.n_created = int(np.count_nonzero(water))
        self.next_id = len(scene.particles)
        self.inflow_columns = 0  # columns appended so far

    # ---- interaction terms, each for one pair (i, j) with 0 < r < r_e ----

    @ti.func
    def _number_density_term(self, i, j, rij, r, inv_r):
        return w(r, inv_r, self.re)  # eq. (10): every kind counts, dummies included

    @ti.func
    def _laplacian_term(self, i, j, rij, r, inv_r):
        # walls have zero velocity (no-slip); dummies take no part
        return ti.select(self.particles[j].kind != DUMMY, w(r, inv_r, self.re), 0.0) * \
            (self.particles[j].v - self.particles[i].v)  # eq. (4), before its coefficient

    @ti.func
    def _pressure_gradient_term(self, i, j, rij, r, inv_r):
        # dummies only complete number density
        weight = ti.select(self.particles[j].kind != DUMMY, w_grad(r, inv_r, self.re), 0.0)
        return (self.particles[j].p + self.particles[i].p) * weight * inv_r * inv_r * rij  # eq. (3), before its coefficient

    @ti.func
    def _collision_term(self, i, j, rij, r, inv_r):
        # Koshizuka et al. (1998): a pair closer than alpha l0 that approaches exchanges momentum
        # along its line of centres with restitution e; a wall or inflow particle does not give way.
        normal = rij * inv_r
        approach = (self.particles[i].v - self.particles[j].v).dot(normal)
        kind = self.particles[j].kind
        share = ti.select(kind == FLUID, 0.5, 1.0) * (1.0 + self.restitution)
        hit = (r < self.collision_r) & (approach > 0.0) & (kind != DUMMY)
        return ti.select(hit, -share * approach, 0.0) * normal

    # ---- stages ----

    @ti.kernel
    def _viscosity(self):
        """Stage 1a, at r^n: nu <lap u>_i by eq. (4), into acc (fluid only)."""
        for i in range(self.state.n_live[None]):
            if self.particles[i].kind == FLUID:
                lap = self.grid.neighbour_sum(self.particles, i, self._laplacian_term, ti.math.vec2(0.0))
                self.acc[i] = self.nu * self.lap_coeff * lap

    @ti.kernel
    def _predict(self, dt: float):
        """Stage 1b, the explicit part of eq. (2): u* = u + dt (nu <lap u> + g), r* = r + dt u*.
        Inflow particles move at their prescribed velocity; fluid past the outlet is removed."""
        ti.loop_config(serialize=self.serial)
        for i in range(self.state.n_live[None]):
            kind = self.particles[i].kind
            if kind == FLUID:
                a = ti.math.vec2(0.0)
                if ti.static(self.viscosity):
                    a += self.acc[i]
                if ti.static(self.gravity):
                    a += ti.math.vec2(self.g)
                v = self.particles[i].v + dt * a
                self.particles[i].v = v
                self.particles[i].x += dt * v
                if ti.static(self.has_outflow):
                    if self.particles[i].x.x > self.x_outlet:
                        self.particles[i].kind = VACANT
                        ti.atomic_add(self.n_removed[None], 1)
            if ti.static(self.has_inflow):
                if kind == INFLOW:
                    self.particles[i].x += dt * self.particles[i].v
                    if self.particles[i].x.x > self.x_inlet:
                        self.particles[i].kind = FLUID
                elif kind == FLUID:  # fluid that flows back into the inflow zone leaves through the inlet
                    x = self.particles[i].x
                    if self.x_inflow_start <= x.x < self.x_inlet and self.y_inflow[0] <= x.y < self.y_inflow[1]:
                        self.particles[i].kind = VACANT
                        ti.atomic_add(self.n_removed[None], 1)

    @ti.kernel
    def _collide(self, dt: float):
        """Collision model at r*: velocity changes into acc, then u* += du and r* += dt du."""
        for i in range(self.state.n_live[None]):
            if self.particles[i].kind == FLUID:
                self.acc[i] = self.grid.neighbour_sum(self.particles, i, self._collision_term, ti.math.vec2(0.0))
        self.collision_shift[None] = 0.0
        ti.loop_config(serialize=self.serial)
        for i in range(self.state.n_live[None]):
            if self.particles[i].kind == FLUID:
                du = self.acc[i]
                self.particles[i].v += du
                self.particles[i].x += dt * du
                ti.atomic_max(self.collision_shift[None], dt * du.norm())

    @ti.kernel
    def _density_and_pressure(self):
        """Stage 2, at r*: number density n_i (eq. 10; rho/rho0 = n/n0) and P_i = c^2 (rho - rho0)^+ (eq. 9)."""
        for i in range(self.state.n_live[None]):
            if self.particles[i].kind != DUMMY:
                n = self.grid.neighbour_sum(self.particles, i, self._number_density_term, 0.0)
                self.particles[i].n = n
                rho = self.rho0 * n / self.n0
                self.particles[i].p = ti.max(self.c2 * (rho - self.rho0), 0.0)

    @ti.kernel
    def _correct(self, dt: float):
        """Stages 3 and 4: <grad P>_i by eq. (3), then u^{n+1} = u* - dt <grad P> / rho0 and
        r^{n+1} = r* + dt (u^{n+1} - u*)."""
        for i in range(self.state.n_live[None]):
            if self.particles[i].kind == FLUID:
                grad = self.grid.neighbour_sum(self.particles, i, self._pressure_gradient_term,
                                               ti.math.vec2(0.0))
                self.acc[i] = self.grad_coeff * grad / self.rho0
        self.max_shift[None] = 0.0
        if ti.static(self.guard):
            self.step_max[0] = 0.0
            self.step_max[1] = 0.0
        ti.loop_config(serialize=self.serial)
        for i in range(self.state.n_live[None]):
            if self.particles[i].kind == FLUID:
                du = -dt * self.acc[i]
                self.particles[i].v += du
                self.particles[i].x += dt * du
                ti.atomic_max(self.max_shift[None], dt * du.norm())
                if ti.static(self.guard):
                    ti.atomic_max(self.step_max[0], self.particles[i].v.norm())
                    ti.atomic_max(self.step_max[1], (self.acc[i] - ti.math.vec2(self.g)).norm())

    def step(self) -> None:
        dt = self.dt
        if self.viscosity:
            if not self._bins_hold():
                self.grid.bin(self.state)  # neighbours at r^n for the Laplacian
            self._viscosity()
        self._predict(dt)  # u*, r*; inflow moves, outflow removes
        if self.inflow is not None:
            self._feed_inflow(self.time + dt)
        self.grid.bin(self.state)  # neighbours at r*
        if self.collision:
            self._collide(dt)
            if self.collision_shift[None] > self.grid.skin:
                self.grid.bin(self.state)
        self._density_and_pressure()  # n*, P
        self._correct(dt)  # grad P; u^{n+1}, r^{n+1}
        self._binned_at_step = self.steps
        self.time += dt
        self.steps += 1

    def _feed_inflow(self, t: float) -> None:
        """Append a column of INFLOW particles at the upstream end each time the inflow has moved l0."""
        inflow, l0 = self.inflow, self.physics.l0
        travelled = inflow.velocity * t
        due = math.floor(travelled / l0 + 1e-9)
        while self.inflow_columns < due:
            self.inflow_columns += 1
            x = inflow.x_start + 0.5 * l0 + (travelled - self.inflow_columns * l0)
            y = inflow.bed + (np.arange(inflow.rows) + 0.5) * l0
            positions = np.stack([np.full(inflow.rows, x), y], axis=1)
            velocities = np.tile([inflow.velocity, 0.0], (inflow.rows, 1))
            self.append(positions, velocities, np.full(inflow.rows, int(Kind.INFLOW)))

    def step_extremes(self) -> tuple:
        """Max fluid speed and acceleration of the last step (with Effect.TIME_STEP_GUARD)."""
        values = self.step_max.to_numpy()
        return float(values[0]), float(values[1])

    def _bins_hold(self) -> bool:
        """True if the last bin (at r* of the previous step) is still exact for the current positions."""
        return self._binned_at_step == self.steps - 1 and self.max_shift[None] <= self.grid.skin

    # ---- adding and removing particles (slots past n_live are reused) ----

    @ti.kernel
    def _append(self, x: ti.types.ndarray(), v: ti.types.ndarray(), kind: ti.types.ndarray(), first_id: ti.i32):
        start = self.state.n_live[None]
        for k in range(x.shape[0]):
            slot = start + k
            self.particles[slot].x = ti.math.vec2(x[k, 0], x[k, 1])
            self.particles[slot].v = ti.math.vec2(v[k, 0], v[k, 1])
            self.particles[slot].p = 0.0
            self.particles[slot].n = 0.0
            self.particles[slot].kind = kind[k]
            self.particles[slot].id = first_id + k
        self.state.n_live[None] = start + x.shape[0]

    def append(self, positions, velocities, kinds) -> range:
        """Add particles after the live ones; returns their ids. Water particles count as created."""
        kinds = np.asarray(kinds, np.int32)
        count = len(kinds)
        live = self.state.n_live[None]
        if live + count > self.state.capacity:
            raise CapacityError(f"particle capacity {self.state.capacity} exceeded ({live} live + {count} new)")
        real = np.float64 if self.state.real == ti.f64 else np.float32
        self._append(np.ascontiguousarray(positions, real), np.ascontiguousarray(velocities, real), kinds,
                     self.next_id)
        ids = range(self.next_id, self.next_id + count)
        self.next_id += count
        self.n_created += int(np.count_nonzero((kinds == FLUID) | (kinds == INFLOW)))
        self._binned_at_step = -2  # new particles are in no cell yet
        return ids

    @ti.kernel
    def _vacate_ids(self, lo: ti.i32, hi: ti.i32):
        for i in range(self.state.n_live[None]):
            if lo <= self.particles[i].id < hi and self.particles[i].kind != FLUID and self.particles[i].kind != INFLOW:
                self.particles[i].kind = VACANT

    def remove_walls(self, ids: range) -> None:
        """Remove the WALL and DUMMY particles with these ids (e.g. a structure being rebuilt)."""
        self._vacate_ids(ids.start, ids.stop)
        self._binned_at_step = -2

    @ti.kernel
    def _vacate_fluid_near(self, points: ti.types.ndarray(), radius: float) -> ti.i32:
        removed = 0
        for i in range(self.state.n_live[None]):
            if self.particles[i].kind == FLUID:
                for k in range(points.shape[0]):
                    d = self.particles[i].x - ti.math.vec2(points[k, 0], points[k, 1])
                    if d.norm() < radius and self.particles[i].kind == FLUID:
                        self.particles[i].kind = VACANT
                        removed += 1
        self.n_removed[None] += removed
        return removed

    def remove_fluid_near(self, points, radius: float) -> int:
        """Remove fluid closer than ``radius`` to any of ``points`` (counted as removed in the ledger)."""
        real = np.float64 if self.state.real == ti.f64 else np.float32
        removed = self._vacate_fluid_near(np.ascontiguousarray(points, real), radius)
        self._binned_at_step = -2
        return int(removed)

    @ti.kernel
    def _count_water(self) -> ti.i32:
        count = 0
        for i in range(self.state.n_live[None]):
            if self.particles[i].kind == FLUID or self.particles[i].kind == INFLOW:
                count += 1
        return count

    def ledger(self) -> dict:
        """Water particles: created (initial and inflow), removed (outflow and displaced), left the
        domain, and present; ``balanced`` is created == present + removed + left."""
        present = int(self._count_water())
        removed, left = int(self.n_removed[None]), int(self.grid.n_left[None])
        return {"created": self.n_created, "removed": removed, "left_domain": left, "present": present,
                "balanced": self.n_created == present + removed + left}

    # ---- the whole state, for checkpoints ----

    def export_state(self, particles: dict = None) -> dict:
        """Everything the next step depends on: the live particles in slot order, the cell ranges
        (so that a resumed run sums over neighbours in the same order) and the counters.
        ``particles`` may pass an earlier snapshot instead (its cell ranges are then not kept)."""
        snap = particles if particles is not None else self.state.snapshot()
        exact = particles is None and self._bins_hold()
        return {
            **{f"particle_{name}": array for name, array in snap.items()},
            "cell_start": self.grid.start.to_numpy() if exact else np.zeros(0, np.int32),
            "scalars": np.array([self.time, self.steps, self.n_created, self.next_id, self.inflow_columns,
                                 int(self.n_removed[None]), int(self.grid.n_left[None]),
                                 int(self.grid.n_nonfinite[None]), float(self.max_shift[None]), self.dt],
                                np.float64),
        }

    def import_state(self, data: dict) -> None:
        n = len(data["particle_kind"])
        if n > self.state.capacity:
            raise CapacityError(f"the checkpoint holds {n} particles, more than the capacity {self.state.capacity}")
        full = self.state.particles.to_numpy()
        for name in full:
            full[name][:n] = data[f"particle_{name}"]
            full[name][n:] = -1 if name == "kind" else 0
        self.state.particles.from_numpy(full)
        self.state.n_live[None] = n
        s = data["scalars"]
        self.time = float(s[0])
        self.steps, self.n_created, self.next_id, self.inflow_columns = (int(v) for v in s[1:5])
        self.n_removed[None], self.grid.n_left[None], self.grid.n_nonfinite[None] = (int(v) for v in s[5:8])
        self.max_shift[None] = float(s[8])
        self.dt = float(s[9])
        if len(data["cell_start"]):
            self.grid.start.from_numpy(data["cell_start"])
            self._binned_at_step = self.steps - 1
        else:
            self._binned_at_step = -2

    # ---- measurements ----

    def counts(self) -> dict:
        kinds = self.state.snapshot()["kind"]
        return {"live": int(len(kinds)), "fluid": int(np.count_nonzero(kinds == FLUID)),
                "inflow": int(np.count_nonzero(kinds == INFLOW)),
                "wall": int(np.count_nonzero(kinds == WALL)), "dummy": int(np.count_nonzero(kinds == DUMMY)),
                "left_domain": int(self.grid.n_left[None])}
