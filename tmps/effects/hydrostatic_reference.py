"""The pressure gradient about a local hydrostatic reference: still water that carries no load.

The paper's gradient (3) sums, over each pair, (P_i + P_j) r_ij w / |r_ij|^2: each pair pushes
apart with its whole pressure, so particles on their lattice resist shear with a stiffness that
grows with P, that is with depth (docs/bodies.md, "What holds it"). With
``pressure_gradient=hydrostatic_reference`` the pressure is split as P = R + P', where R is the
hydrostatic pressure of the water standing above each point,

    R(x, y) = S(x, y) rho_w g max(eta(x, y) - y, 0),

and only P' goes through the pairs of (3), while R's gradient is taken exactly:

    <grad P>_i = d / n0 sum_j (P'_i + P'_j + 2 P_b) r_ij w / |r_ij|^2 + grad R(x_i),

P'_i = P_i - R(x_i), P_b the ``background_pressure`` (0 by default). This is the splitting of the
pressure into a hydrostatic and a dynamic part that non-hydrostatic ocean and river models use
(e.g. Casulli & Stelling 1998, J. Hydraul. Eng. 124; Marshall et al. 1997, MITgcm), applied to the
particle gradient as SPH codes subtract a background or hydrostatic pressure from the pair form
(Colagrossi & Landrini 2003's and Adami, Hu & Adams 2013's background pressure, Sun et al. 2017's
tensile-instability control: the pair form's stiffness is proportional to the pressure the pairs
carry). The lattice's stiffness is then that of P' + P_b, the pressure's departure from
hydrostatic, and no longer grows with depth; the water below eta feels -grad R / rho_w = g (-d eta/dx, 1)
with gravity, the surface slope's force (added in the prediction, as gravity is).

eta is the level of the water standing over the point: the neighbour grid's area is cut into
cells 2 l0 square; a cell is wet if it holds a water particle or a rigid body's particle, and a run
of wet cells down a column (one dry cell bridged) is a body of water. Its level is where the water's
own pressure, carried up hydrostatically from the cell under its top one, reaches zero (the mean
of y + P / (rho_w g) there; the top cell's pressure is cut at zero); under a floating body (a run
whose top is the body's) it is the level beside it, interpolated at the same row. eta is smoothed
over five columns and followed over ``reference_level_time`` (1 s; a level that follows the
particles within 0.02 s shakes a still tank apart in 0.4 s), and interpolated linearly in x between
the columns' centres. R is then weighted by S, the cells' fullness (bilinear between their
centres; a cell is full with three of the four particles the lattice puts there, counting water,
wet walls and bodies, a body's inside included; followed over FULL_TIME): a runs' level bridges
spray and thin sheets, which at P = 0 an unweighted R would hold up (the plunging flume then blew
up after 2.2 s). grad R is the gradient of this R, the R the pairs see.

Limits (docs/bodies.md): not with sand (refused).

Momentum: the pairs of P' are equal and opposite (P'_i + P'_j is symmetric), so the water's own
exchange with itself and with a body's WALL particles keeps momentum to round-off, as (3) does. The
R part is a body force on the water, as gravity is; its reaction on a body is -integral of R n over
the body's open faces (tmps/effects/bodies.py), so that a body in still water feels its buoyancy
from R and only the departures from hydrostatic through the pairs. A rigid floor takes R's reaction
as it takes gravity's.
"""
from dataclasses import dataclass
import math

import numpy as np
import taichi as ti

from tmps.effects.base import Effect, InStepRuntime, Parameter, carried_by
from tmps.kinds import Kind
from tmps.shapes import RECTANGLE

FLUID, INFLOW, WALL, DUMMY = int(Kind.FLUID), int(Kind.INFLOW), int(Kind.WALL), int(Kind.DUMMY)
CELL_OVER_L0 = 2  # a cell's width and height in l0: four particles on the lattice, none only in a gap
FULL = 3  # a cell holding this many of the four particles the lattice puts there is full
FULL_TIME = 0.5  # [s] over which a cell's fullness is followed
GAP_ROWS = 2  # dry rows that end a body of water (one dry row is bridged)
SMOOTH_COLUMNS = 2  # the surface is smoothed with triangular weights over this many columns each side
NO_WATER = -1.0e9  # eta where a cell holds no standing water


@dataclass(frozen=True)
class HydrostaticReference(Effect):
    name = "hydrostatic_reference"
    sets_pressure_pairs = True
    pairs_equal_and_opposite = True  # P'_i + P'_j: the bodies may keep the pairs' reactions
    step_order = 80  # as the local-minimum gradient: after the pressure's effects, before the bodies' reaction
    background: float = 0.0
    level_time: float = 1.0
    parameters = (Parameter("background_pressure", float, 0.0, "with pressure_gradient=hydrostatic_reference: the "
                            "pressure P_b every pair of (3) carries over the hydrostatic [Pa]", field="background",
                            low=0.0, high=1.0e4),
                  Parameter("reference_level_time", float, 1.0, "with pressure_gradient=hydrostatic_reference: the "
                            "time over which the reference's surface follows the particles' [s]", field="level_time",
                            low=0.0, high=10.0, open_low=True))

    @classmethod
    def from_params(cls, p):
        return cls(p.background_pressure, p.reference_level_time) if p.pressure_gradient == "hydrostatic_reference" else None


@carried_by(HydrostaticReference)
@ti.data_oriented
class HydrostaticReferenceRuntime(InStepRuntime):

    def __init__(self, record, solver):
        super().__init__(record, solver)
        grid, l0 = solver.grid, solver.l0
        self.l0 = float(l0)
        self.x0, self.y0 = (float(v) for v in grid.origin)
        self.size = float(CELL_OVER_L0 * l0)  # a cell's width and height
        self.n_columns = max(2, int(math.ceil(grid.nx * grid.cell[0] / self.size)))
        self.n_rows = max(2, int(math.ceil(grid.ny * grid.cell[1] / self.size)))
        self.rho_g = float(solver.rho0 * -solver.g[1])
        self.rho = float(solver.rho0)
        self.pb = float(record.background)
        lo, hi = solver.moving_solid_ids
        self.solid_lo, self.solid_hi = int(lo), int(hi)
        self.top = ti.field(float, shape=(self.n_columns, self.n_rows))  # the highest water particle in a cell
        self.head = ti.field(float, shape=(self.n_columns, self.n_rows))  # the sum of its water's y + P / (rho g)
        self.count = ti.field(ti.i32, shape=(self.n_columns, self.n_rows))
        self.filled = ti.field(ti.i32, shape=(self.n_columns, self.n_rows))  # water, bodies and wet walls in a cell
        self.full = ti.field(float, shape=(self.n_columns, self.n_rows))  # S_c: whether it is full, followed
        self.solid = ti.field(ti.i8, shape=(self.n_columns, self.n_rows))  # a cell holds a body's particle
        self.eta_now = ti.field(float, shape=(self.n_columns, self.n_rows))  # the top of its standing water, now
        self.covered = ti.field(ti.i8, shape=(self.n_columns, self.n_rows))  # its water's top is under a body
        self.eta_open = ti.field(float, shape=(self.n_columns, self.n_rows))  # a covered cell's from beside it
        self.eta = ti.field(float, shape=(self.n_columns, self.n_rows))  # the same, smoothed: the reference's
        self.started = ti.field(ti.i32, shape=())
        self.level_time = float(record.level_time)
        self.r = ti.field(float, shape=solver.state.capacity)  # R at each particle, at r*
        self.bodies = None  # the rigid bodies' runtime, if any (it sets itself here)
        solver.reference = self

    # ---- the standing water's top, per cell, at r^n ----

    @ti.func
    def cell_of(self, x):
        c = ti.min(ti.max(ti.cast(ti.floor((x.x - self.x0) / self.size), ti.i32), 0), self.n_columns - 1)
        r = ti.min(ti.max(ti.cast(ti.floor((x.y - self.y0) / self.size), ti.i32), 0), self.n_rows - 1)
        return c, r

    @ti.func
    def _levels_loops(self, go):
        for c, r in ti.ndrange(ti.select(go, self.n_columns, 0), self.n_rows):
            self.top[c, r] = NO_WATER
            self.head[c, r] = 0.0
            self.count[c, r] = 0
            self.solid[c, r] = 0
            self.filled[c, r] = 0
        for i in range(ti.select(go, self.solver.state.n_live[None], 0)):
            kind = self.particles[i].kind
            x = self.particles[i].x
            c, r = self.cell_of(x)
            water = kind == FLUID or kind == INFLOW
            body = (kind == WALL or kind == DUMMY) and self.solid_lo <= self.particles[i].id < self.solid_hi
            if water:
                ti.atomic_max(self.top[c, r], x.y)
                ti.atomic_add(self.head[c, r], x.y + self.particles[i].p / self.rho_g)
                ti.atomic_add(self.count[c, r], 1)
            elif body:
                self.solid[c, r] = 1
            # a cell is full if water, a body or a wall in the water (P > 0) fills most of it
            if water or (kind == WALL and self.particles[i].p > 0.0) or (body and kind == DUMMY):
                ti.atomic_add(self.filled[c, r], 1)
        for c in range(ti.select(go, self.n_columns, 0)):  # each column from the top down
            level = NO_WATER
            dry = GAP_ROWS
            covered = 0  # the body of water's top is under a body (a floating body's bottom)
            for k in range(self.n_rows):
                r = self.n_rows - 1 - k
                wet = self.top[c, r] > NO_WATER or self.solid[c, r] == 1
                if wet:
                    if dry >= GAP_ROWS:
                        level, covered = NO_WATER, 0  # a new body of water: its top is its first water particle
                    dry = 0
                    if level == NO_WATER:
                        if self.top[c, r] > NO_WATER:
                            # where the water's own pressure, carried up hydrostatically from the
                            # cell under the top one (the top row's is cut at zero), reaches zero
                            level = self.top[c, r] + 0.5 * self.l0
                            if r > 0 and self.count[c, r - 1] > 0:
                                level = self.head[c, r - 1] / self.count[c, r - 1]
                        elif self.solid[c, r] == 1:
                            covered = 1
                else:
                    dry += 1
                self.eta_now[c, r] = ti.select(dry >= GAP_ROWS, NO_WATER, level)
                self.covered[c, r] = covered
        # under a floating body, and in a body above the water, the water stands as high as beside
        # it: its level is interpolated in x between the nearest columns at the same row whose water
        # is open to the air
        for c, r in ti.ndrange(ti.select(go, self.n_columns, 0), self.n_rows):
            self.eta_open[c, r] = self.eta_now[c, r]
            if (self.covered[c, r] == 1 and self.eta_now[c, r] > NO_WATER) or (self.solid[c, r] == 1 and self.eta_now[c, r] == NO_WATER):
                left, right = -1, -1
                for d in range(1, self.n_columns):
                    if left < 0 and c - d >= 0:
                        if self.covered[c - d, r] == 0 and self.eta_now[c - d, r] > NO_WATER:
                            left = c - d
                    if right < 0 and c + d < self.n_columns:
                        if self.covered[c + d, r] == 0 and self.eta_now[c + d, r] > NO_WATER:
                            right = c + d
                if left >= 0 and right >= 0:
                    f = (c - left) / (right - left)
                    self.eta_open[c, r] = (1.0 - f) * self.eta_now[left, r] + f * self.eta_now[right, r]
                elif left >= 0:
                    self.eta_open[c, r] = self.eta_now[left, r]
                elif right >= 0:
                    self.eta_open[c, r] = self.eta_now[right, r]
        # the surface a particle's top gives jumps by a fraction of l0 as particles pass between
        # columns; the reference follows it smoothed over five columns and over ``level_time``
        keep = ti.select(self.started[None] == 1, ti.exp(-self.solver.dt_field[None] / self.level_time), 0.0)
        for c, r in ti.ndrange(ti.select(go, self.n_columns, 0), self.n_rows):
            now = self.eta_open[c, r]
            before = ti.select(self.started[None] == 1, self.eta[c, r], NO_WATER)
            if now == NO_WATER:
                now = before  # a cell gone dry keeps its level until water returns (none uses it meanwhile)
            elif now > NO_WATER:
                total, weight = (SMOOTH_COLUMNS + 1.0) * now, SMOOTH_COLUMNS + 1.0
                for side in ti.static([s for s in range(-SMOOTH_COLUMNS, SMOOTH_COLUMNS + 1) if s != 0]):
                    n = c + side
                    if 0 <= n < self.n_columns and self.eta_open[n, r] > NO_WATER:
                        total += (SMOOTH_COLUMNS + 1.0 - abs(side)) * self.eta_open[n, r]
                        weight += SMOOTH_COLUMNS + 1.0 - abs(side)
                now = total / weight
                if before > NO_WATER:
                    now = keep * before + (1.0 - keep) * now
            self.eta[c, r] = now
        if ti.static(self.has_bodies()):  # a body's inside is full, where it has no particles too
            self._fill_bodies(go)
        # the cells' fullness, followed over FULL_TIME (spray and a drop in free fall are not full)
        keep_full = ti.select(self.started[None] == 1, ti.exp(-self.solver.dt_field[None] / FULL_TIME), 0.0)
        for c, r in ti.ndrange(ti.select(go, self.n_columns, 0), self.n_rows):
            self.full[c, r] = keep_full * self.full[c, r] + (1.0 - keep_full) * ti.select(self.filled[c, r] >= FULL, 1.0, 0.0)
        self.started[None] = ti.select(go, 1, self.started[None])

    @ti.func
    def _eta_of(self, c, r):
        """The cell's standing water's top, else the next rows' above it (a wall under the water)."""
        e = self.eta[c, r]
        for up in ti.static(range(1, 3)):
            if e == NO_WATER and r + up < self.n_rows:
                e = self.eta[c, r + up]
        return e

    @ti.func
    def at(self, x):
        """R and grad R at point x: S rho_w g (eta - y)+, eta linear in x between the columns' centres
        and S, the cells' fullness, bilinear between their centres (_fullness)."""
        c, r = self.cell_of(x)
        centre = self.x0 + (c + 0.5) * self.size
        side = ti.select(x.x >= centre, 1, -1)
        n = ti.min(ti.max(c + side, 0), self.n_columns - 1)
        here, there = self._eta_of(c, r), self._eta_of(n, r)
        if here == NO_WATER:
            here = there
        if there == NO_WATER or n == c:
            there = here
        rp, grad = 0.0, ti.math.vec2(0.0)
        if here > NO_WATER:
            f = ti.abs(x.x - centre) / self.size
            eta = here + f * (there - here)
            if eta > x.y:
                s, ds = self._fullness(x)
                rp = self.rho_g * s * (eta - x.y)
                grad = self.rho_g * (s * ti.math.vec2(side * (there - here) / self.size, -1.0) + (eta - x.y) * ds)
        return rp, grad

    def has_bodies(self) -> bool:
        return self.bodies is not None

    @ti.func
    def _fill_bodies(self, go):
        contact = self.bodies.contact
        for b in range(ti.select(go, self.bodies.n_bodies, 0)):
            reach = contact.half[b].norm()
            lo_c, lo_r = self.cell_of(contact.x[b] - ti.math.vec2(reach))
            hi_c, hi_r = self.cell_of(contact.x[b] + ti.math.vec2(reach))
            co, sn = ti.cos(contact.theta[b]), ti.sin(contact.theta[b])
            for c in range(lo_c, hi_c + 1):
                for r in range(lo_r, hi_r + 1):
                    q = ti.math.vec2(self.x0 + (c + 0.5) * self.size, self.y0 + (r + 0.5) * self.size)
                    local = q - contact.x[b]
                    local = ti.math.vec2(co * local.x + sn * local.y, -sn * local.x + co * local.y)
                    inside = local.norm() <= contact.half[b].x  # a disc
                    if contact.shape[b] == RECTANGLE:
                        inside = ti.abs(local.x) <= contact.half[b].x and ti.abs(local.y) <= contact.half[b].y
                    if inside:
                        ti.atomic_add(self.filled[c, r], FULL)

    @ti.func
    def _fullness(self, x):
        """S and grad S at x: the cells' fullness, bilinear between their centres."""
        u = (x.x - self.x0) / self.size - 0.5
        v = (x.y - self.y0) / self.size - 0.5
        c0 = ti.min(ti.max(ti.cast(ti.floor(u), ti.i32), 0), self.n_columns - 2)
        r0 = ti.min(ti.max(ti.cast(ti.floor(v), ti.i32), 0), self.n_rows - 2)
        fu = ti.min(ti.max(u - c0, 0.0), 1.0)
        fv = ti.min(ti.max(v - r0, 0.0), 1.0)
        s, ds = 0.0, ti.math.vec2(0.0)
        for a, b in ti.static(ti.ndrange(2, 2)):
            bu = ti.select(a == 1, fu, 1.0 - fu)
            bv = ti.select(b == 1, fv, 1.0 - fv)
            full = self.full[c0 + a, r0 + b]
            s += bu * bv * full
            ds += ti.math.vec2(ti.select(a == 1, 1.0, -1.0) * bv / self.size, ti.select(b == 1, 1.0, -1.0) * bu / self.size) * full
        return s, ds

    # ---- R at the particles (at r*), the pairs' pressure and the prediction's force ----

    @ti.func
    def _reference_loops(self, go):
        for i in range(ti.select(go, self.solver.state.n_live[None], 0)):
            kind = self.particles[i].kind
            if kind != DUMMY:
                rp, _ = self.at(self.particles[i].x)
                self.r[i] = rp

    @ti.func
    def pressure_pair(self, i, j):
        """The scalar of pair (i, j) in place of (3)'s P_i + P_j."""
        return self.particles[i].p + self.particles[j].p - self.r[i] - self.r[j] + 2.0 * self.pb

    @ti.func
    def predict_particle(self, i, kind, dt):
        if kind == FLUID:
            _, grad = self.at(self.particles[i].x)
            a = -grad / self.rho  # -grad R / rho_w: (0, g) below a level surface
            self.particles[i].v += dt * a
            self.particles[i].x += dt * dt * a

    # the one-launch step's hook (tmps/solver.py)
    @ti.func
    def pressure_loops(self, lists: ti.template(), go):
        self._reference_loops(go)

    @ti.kernel
    def _levels(self):
        self._levels_loops(True)

    @ti.kernel
    def _reference(self):
        self._reference_loops(True)

    def before_predict(self) -> None:
        self._levels()

    def after_pressure(self) -> None:
        self._reference()

    def export_state(self) -> dict:
        return {"eta": self.eta.to_numpy(), "full": self.full.to_numpy(), "started": np.array(self.started[None])}

    def import_state(self, data: dict) -> None:
        if data:
            self.eta.from_numpy(np.asarray(data["eta"]))
            self.full.from_numpy(np.asarray(data["full"]))
            self.started[None] = int(data["started"])
