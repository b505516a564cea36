"""The E-MPS solver (Oochi, Koshizuka & Sakai 2010), equations as numbered in the source paper.

One step, as ``step`` reads:
  1. u* = u^n + dt (nu <lap u> + g),  r* = r^n + dt u*          eq. (2) explicit part, (4)
  2. at r*: number density n* (10); pressure P (9); the effects' hooks after it (smoothing)
  3. <grad P> (3)
  4. u^{n+1} = u* - dt / rho0 <grad P>,  r^{n+1} = r* + dt (u^{n+1} - u*)
Continuity (1) holds through (9) and (10): a particle's pressure rises with its number density.

Every neighbour sum runs over the neighbour lists (neighbours.py), which are rebuilt only when a
particle has moved more than half their skin since the last build, when particles were added, or
when a structure was rebuilt. The prediction and correction kernels return the largest such move,
so the host decides without another launch. When no effect acts on the host inside the step, the
four stages run in one launch (``_whole_step``); if the lists broke at r*, one more launch builds
them there and finishes the step (``_rebuild_and_finish``).

The effects a scene names (tmps/effects) plug in at named points: per-particle functions inside
the prediction kernel (inflow, outflow) and the correction kernel (time-step guard), host code after
the prediction (new inflow), kernels at r* (collision) and after the pressure (smoothing), and a serial tail at the end of the
correction (the guard's next dt). Effects the scene does not name are neither built, compiled nor
launched. The time step lives in a field (``dt_field``) that every kernel reads, so a guard can set
it on the device. The body force is (g_x, -g).

Particle ledger (water = FLUID and INFLOW particles): created = present + removed + left_domain,
exactly, at every step. A removed particle's slot is VACANT and parked far away (``vacate``) until
the next build drops it, so the lists need no rebuild when water leaves.
"""
from dataclasses import dataclass
import math
from types import SimpleNamespace
import typing

import numpy as np
import taichi as ti

from tmps.effects import FreeSlip, Gravity, Viscosity
from tmps.errors import require
from tmps.kinds import Kind
from tmps.neighbours import NeighbourGrid
from tmps.runtime import serialize_light_loops
from tmps.state import DeviceCount, ParticleState
from tmps.timers import StageTimes
from tmps.weights import w, w_grad

DIM = 2
SKIN_OVER_L0 = 0.5  # neighbour-list skin, in units of l0: lists hold while moves stay below half of it
CAPACITY_STEP = 2048  # slots come in whole steps: scenes of nearly the same size share compiled kernels (the offline cache keys on field shapes)
PARKED_Y = 1.0e5  # where a removed particle waits for the next build [m]: beyond every r_e + skin
HOST_HOOKS = (("before_predict", "before the prediction"), ("after_predict", "after the prediction"), ("at_rstar", "at r*"),
              ("after_pressure", "after the pressure"), ("after_correct", "after the correction"))  # the effects' host code in the step, and where it runs

FLUID, WALL, DUMMY, INFLOW, VACANT = (int(k) for k in (Kind.FLUID, Kind.WALL, Kind.DUMMY, Kind.INFLOW,
                                                       Kind.VACANT))


class CapacityError(RuntimeError):
    """More particles than the solver's fixed capacity."""


@dataclass
class SolverState:
    """A solver's whole state as numpy arrays and numbers (``Solver.give_state``, ``take_state``)."""

    particles: dict  # name -> array over the live slots (x, v, p, n, kind, id)
    lists: typing.Optional[dict]  # the neighbour lists (x_ref, count, index), or None: rebuilt on resume
    counters: dict  # name -> number: time, steps, the ledger's counts, the largest move, dt
    effects: dict  # effect name -> its runtime's export_state()


@ti.data_oriented
class Solver:
    def __init__(self, scene, capacity: int = None):
        ph = scene.physics
        self.physics = ph
        self.viscosity = scene.has(Viscosity)
        self.gravity = scene.has(Gravity)
        self.free_slip = scene.has(FreeSlip)
        self.n0 = ph.n0
        self.re = ph.re
        # derived constants of the operators, computed once on the host
        self.grad_coeff = DIM / ph.n0_grad  # eq. (3)
        self.lap_coeff = 2.0 * DIM / (ph.lambda0 * ph.n0)  # eq. (4)
        self.c2 = ph.c * ph.c  # eq. (9)
        self.rho0 = ph.rho
        self.nu = ph.nu
        self.g = (ph.g_x, -ph.g)
        self.serial = serialize_light_loops()  # O(1)-per-particle loops

        capacity = capacity or scene.capacity or len(scene.particles)
        capacity = -(-capacity // CAPACITY_STEP) * CAPACITY_STEP  # see CAPACITY_STEP
        # all fields together, before any kernel runs: the core's, the grid's, then the effects'
        self.state = ParticleState(capacity)
        self.particles = self.state.particles
        grid_options = {}
        for effect in scene.effects:
            grid_options.update(effect.grid_options())
        self.grid = NeighbourGrid(scene.domain, ph.re, capacity, skin=SKIN_OVER_L0 * ph.l0, **grid_options)
        # in the kernels' precision, so that the host and the one-launch step decide alike
        self.half_skin = float(self.state.numpy_real(0.5 * self.grid.skin))
        self.acc = ti.Vector.field(DIM, float, shape=capacity)  # per-particle sum of a stage
        self.dt_field = ti.field(float, shape=())  # the time step of the next step
        self.n_removed = ti.field(ti.i32, shape=())  # water removed by outflow or remove_fluid_near
        self.fluid_steps = DeviceCount()  # fluid particle-steps, counted on the device
        # static in the kernels: (3)'s pair terms are equal and opposite unless an effect sets the pairs' pressure
        self.symmetric_pairs = not any(e.sets_pressure_pairs for e in scene.effects)
        # a body's pressure force may be its WALL particles' reactions where the pairs stay equal and opposite
        self.pairs_equal_and_opposite = all(e.pairs_equal_and_opposite for e in scene.effects if e.sets_pressure_pairs)
        self.reference = None  # set by the hydrostatic reference's runtime (tmps/effects/hydrostatic_reference.py)
        self.l0 = ph.l0
        # the ids [lo, hi) of the particles of moving solids (the rigid bodies), for the effects that tell them from walls
        solids = [e.particle_ids() for e in scene.effects if hasattr(e, "particle_ids")]
        self.moving_solid_ids = (min(lo for lo, _ in solids), max(hi for _, hi in solids)) if solids else (0, 0)
        self.runtimes = [rt for rt in (e.runtime(self) for e in scene.effects) if rt is not None]
        self.on_predict = self.runtimes_with("predict_particle")
        self.on_corrected = self.runtimes_with("corrected_particle")
        self.on_end_of_step = self.runtimes_with("end_of_step")
        self.guard = self.runtime("time_step_guard")
        viscous_pairs = self.runtimes_with("pair_viscosity")
        if len(viscous_pairs) > 1:
            raise ValueError(f"effects: at most one sets the pair viscosity of (4), not {[rt.name for rt in viscous_pairs]}")
        self.pair_viscosity = viscous_pairs[0] if viscous_pairs else None
        self.viscous_pairs = self.pair_viscosity is not None  # static in the kernels
        pressure_pairs = self.runtimes_with("pressure_pair")
        if len(pressure_pairs) > 1:
            raise ValueError(f"effects: at most one sets the pressure of (3)'s pairs, not {[rt.name for rt in pressure_pairs]}")
        self.pressure_form = pressure_pairs[0] if pressure_pairs else None
        densities = self.runtimes_with("particle_density")
        if len(densities) > 1:
            raise ValueError(f"effects: at most one sets the particles' density in (3), not {[rt.name for rt in densities]}")
        self.density_form = densities[0] if densities else None
        self.own_densities = self.density_form is not None  # static in the kernels: else rho0 for every particle
        assert self.symmetric_pairs == (self.pressure_form is None)
        require(self.reference is None or not self.own_densities, "pressure_gradient", "hydrostatic_reference",
                "the hydrostatic reference is of one density (the water's): not with sand; must be pairs")
        # the step's stages as plain callables (kernels, effects' host hooks), looked up once
        self.stages = SimpleNamespace(
            rebuild=self._rebuild, predict=self._predict, density_and_pressure=self._density_and_pressure,
            correct=self._correct, whole_step=self._whole_step, rebuild_and_finish=self._rebuild_and_finish,
            **{hook: [getattr(rt, hook) for rt in self.runtimes_with(hook)] for hook, _ in HOST_HOOKS})
        # The whole step runs in one launch (``_whole_step``) when no effect acts on the host inside
        # it: none at r* or after the pressure, and none after the prediction in this step.
        # Effects ``in_step`` run their share inside that launch too (their host hooks are for the staged path).
        self.in_step = [rt for rt in self.runtimes if rt.in_step]
        self.at_once = not any(getattr(rt, hook) is not None and not rt.in_step for rt in self.runtimes
                               for hook in ("at_rstar", "after_pressure", "after_correct"))
        self.after_predict_due = [rt.after_predict_due for rt in self.runtimes_with("after_predict")]
        self.whole_steps = 0  # steps run in one launch
        self.rebuilt_at_once = 0  # steps run in two: the one-launch step, then the lists built at r* and the rest of it

        self.state.load(scene.particles)
        self._time = 0.0
        self.steps = 0
        self.dt_field[None] = ph.dt
        self._dt = ph.dt  # the host's copy of dt_field when no guard changes it
        water = (scene.particles.kinds == Kind.FLUID) | (scene.particles.kinds == Kind.INFLOW)
        self.n_created = int(np.count_nonzero(water))
        self.next_id = len(scene.particles)
        if self.guard is not None:
            self.guard.start()
        # lists, number density and pressure of the initial state (eqs. 10, 9) and the effects acting
        # on the pressure, so that t = 0 has them too; not those that run inside the step (in_step:
        # the bodies' reactions, the local minimum), which every step recomputes before it uses them
        # and whose staged kernels a one-launch run would otherwise compile for this call alone
        self._rebuild()
        self._density_and_pressure(self.grid.lists)
        for rt in self.runtimes_with("after_pressure"):
            if not rt.in_step:
                rt.after_pressure()
        self._move = 0.0  # the largest move since the build, at the current positions

    def runtimes_with(self, hook: str) -> list:
        """The runtimes that plug into the step at ``hook`` (EffectRuntime's names)."""
        return [rt for rt in self.runtimes if getattr(rt, hook) is not None]

    def runtime(self, name: str):
        """The runtime of the named effect, or None if the scene does not name it."""
        return next((rt for rt in self.runtimes if rt.name == name), None)

    # ---- time, held on the device when a guard sets dt ----

    @property
    def dt(self) -> float:
        """The time step of the next step."""
        return float(self.dt_field[None]) if self.guard is not None else self._dt

    @property
    def dt_max(self) -> float:
        """No step is longer than this (the scene's dt)."""
        return self.physics.dt

    @property
    def time(self) -> float:
        if self.guard is not None:
            for dt in self.guard.drain_log():
                self._time += float(dt)
        return self._time

    def time_after_step(self) -> float:
        """The time the current step ends at (asked during the step or just before it)."""
        return self.time + self.dt

    @property
    def fluid_particle_steps(self) -> int:
        """The sum over the steps so far of the fluid particles each step moved."""
        return self.fluid_steps.total

    # ---- interaction terms, each for one pair (i, j) with 0 < r < r_e: public, so that an effect that
    # answers the water (the rigid bodies' reactions, tmps/effects/bodies.py) sums the very same terms ----

    @ti.func
    def number_density_term(self, i, j, rij, r, inv_r):
        return w(r, inv_r, self.re)  # eq. (10): every kind counts, dummies included

    @ti.func
    def pressure_of(self, n):
        """P = c^2 (rho - rho0) of eq. (9) before its cut at zero, with rho / rho0 = n / n0 (eq. 10)."""
        rho = self.rho0 * n / self.n0
        return self.c2 * (rho - self.rho0)

    @ti.func
    def laplacian_term(self, i, j, rij, r, inv_r):
        # walls have zero velocity (no-slip), or take no part (free slip); dummies take no part (not summed)
        weight = w(r, inv_r, self.re)
        if ti.static(self.free_slip):
            weight = ti.select(self.particles[j].kind != WALL, weight, 0.0)
        term = weight * (self.particles[j].v - self.particles[i].v)  # eq. (4), before its coefficient
        if ti.static(self.viscous_pairs):
            term *= self.pair_viscosity.pair_viscosity(i, j)  # the pair's viscosity in place of nu
        return term

    @ti.func
    def pressure_gradient_term(self, i, j, rij, r, inv_r):
        # dummies only complete number density (not summed)
        if ti.static(self.symmetric_pairs):
            return (self.particles[j].p + self.particles[i].p) * w_grad(r, inv_r, self.re) * inv_r * inv_r * rij  # eq. (3), before its coefficient
        else:  # an effect's form of the pair's pressure (tmps/effects/pressure_gradient.py)
            return self.pressure_form.pressure_pair(i, j) * w_grad(r, inv_r, self.re) * inv_r * inv_r * rij

    @ti.func
    def vacate(self, i):
        """Remove water particle i: its slot is VACANT, parked where no list reaches, until the next build."""
        self.particles[i].kind = VACANT
        self.particles[i].x.y = PARKED_Y
        ti.atomic_add(self.n_removed[None], 1)

    # ---- stages ----

    @ti.func
    def _predict_loops(self, lists: ti.template()):
        dt = self.dt_field[None]
        if ti.static(self.viscosity):
            for i in range(self.state.n_live[None]):
                if self.particles[i].kind == FLUID:
                    lap = self.grid.neighbour_sum_without_dummies(lists, self.particles, i, self.laplacian_term,
                                                                  ti.math.vec2(0.0))
                    if ti.static(not self.viscous_pairs):
                        self.acc[i] = self.nu * self.lap_coeff * lap
                    else:  # the viscosity is in the pairs' terms
                        self.acc[i] = self.lap_coeff * lap
        # The loop's largest move and (in the correction) its count of fluid particles are
        # reductions into kernel-scope scalars: atomic in a parallel loop (GPUs), in a register in
        # a serial one (CPUs), where an atomic update of a field per particle costs a memory round trip.
        moved = 0.0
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
            for effect in ti.static(self.on_predict):
                effect.predict_particle(i, kind, dt)
            ti.atomic_max(moved, self.grid.move_of(self.particles, i))
        return moved

    @ti.func
    def _density_loop(self, lists: ti.template(), count):
        for i in range(count):
            kind = self.particles[i].kind
            if kind != DUMMY and kind != VACANT:
                n = self.grid.neighbour_sum(lists, self.particles, i, self.number_density_term, 0.0)
                self.particles[i].n = n
                self.particles[i].p = ti.max(self.pressure_of(n), 0.0)

    @ti.func
    def _correct_loops(self, lists: ti.template(), count):
        dt = self.dt_field[None]
        for i in range(count):
            if self.particles[i].kind == FLUID:
                grad = self.grid.neighbour_sum_without_dummies(lists, self.particles, i,
                                                               self.pressure_gradient_term, ti.math.vec2(0.0))
                if ti.static(not self.own_densities):
                    self.acc[i] = self.grad_coeff * grad / self.rho0
                else:  # each particle's own density (two phases: tmps/effects/sand.py)
                    self.acc[i] = self.grad_coeff * grad / self.density_form.particle_density(i)
        moved = 0.0
        fluid = 0  # fluid particles moved
        ti.loop_config(serialize=self.serial)
        for i in range(count):
            kind = self.particles[i].kind
            if kind == FLUID:
                du = -dt * self.acc[i]
                self.particles[i].v += du
                self.particles[i].x += dt * du
                fluid += 1
                for effect in ti.static(self.on_corrected):
                    effect.corrected_particle(i, self.acc[i])
            ti.atomic_max(moved, self.grid.move_of(self.particles, i))
        self.fluid_steps.device[None] += fluid
        return moved

    @ti.func
    def _end_of_step_hooks(self):
        for effect in ti.static(self.on_end_of_step):
            effect.end_of_step()

    @ti.func
    def _finish_step(self, lists: ti.template(), go):
        """Stages 2 to 4 as ``_density_and_pressure`` and ``_correct`` run them, if ``go`` (the
        lists hold at r*). Returns the largest move since the lists were built, or infinity if not
        ``go``: then no particle was visited (the loops run over none)."""
        count = ti.select(go, self.state.n_live[None], 0)
        self._density_loop(lists, count)
        for effect in ti.static(self.in_step):
            effect.pressure_loops(lists, go)
        moved = self._correct_loops(lists, count)
        for effect in ti.static(self.in_step):
            moved = ti.max(moved, effect.motion_loops(go))
        if go:
            self._end_of_step_hooks()
        return ti.select(go, moved, ti.math.inf)

    @ti.kernel
    def _predict(self, lists: ti.template()) -> float:
        """Stage 1, the explicit part of eq. (2): nu <lap u>_i by eq. (4) at r^n (fluid only), then
        u* = u + dt (nu <lap u> + g), r* = r + dt u*; then the effects' particle hooks (inflow
        moves, outflow removes). Returns the largest move since the lists were built."""
        return self._predict_loops(lists)

    @ti.kernel
    def _density_and_pressure(self, lists: ti.template()):
        """Stage 2, at r*: number density n_i (eq. 10; rho/rho0 = n/n0) and P_i = c^2 (rho - rho0)^+ (eq. 9)."""
        self._density_loop(lists, self.state.n_live[None])

    @ti.kernel
    def _correct(self, lists: ti.template()) -> float:
        """Stages 3 and 4: <grad P>_i by eq. (3), then u^{n+1} = u* - dt <grad P> / rho0 and
        r^{n+1} = r* + dt (u^{n+1} - u*); the effects' hooks. Returns the largest move since the
        lists were built."""
        moved = self._correct_loops(lists, self.state.n_live[None])
        self._end_of_step_hooks()
        return moved

    @ti.kernel
    def _whole_step(self, lists: ti.template()) -> float:
        """Stages 1 to 4 in one launch, as ``_predict``, ``_density_and_pressure`` and ``_correct``
        would run them, when no effect acts on the host between them. Stages 2 to 4 run only if the
        lists still hold at r*. Returns the largest move since the lists were built, or infinity if
        it stopped after the prediction (the lists broke at r*): one scalar, the cheapest return."""
        for effect in ti.static(self.in_step):
            effect.viscous_loops(lists)
        return self._finish_step(lists, self._predict_loops(lists) <= self.half_skin)

    @ti.kernel
    def _rebuild_and_finish(self, lists: ti.template()) -> float:
        """The rest of a one-launch step that stopped after the prediction (the lists broke at r*),
        in one more launch: the lists built again at r* (bin, build and pack, as
        ``NeighbourGrid.build_lists`` runs them), then stages 2 to 4 as ``_whole_step`` runs them.
        Returns the largest move since the build, or infinity if a list did not fit the lists'
        width: then nothing after the build ran, and the host grows the lists and goes on stage by
        stage."""
        self.grid.bin_loops(self.particles, self.state.scratch, self.state.n_live)
        self.grid.build_loop(self.particles, self.state.n_live, lists)
        fits = self.grid.longest[None] <= lists.width
        self.grid.pack_loops(self.particles, ti.select(fits, self.state.n_live[None], 0), lists)
        for effect in ti.static(self.in_step):
            effect.slot_loops(fits)
        return self._finish_step(lists, fits)

    def step(self) -> None:
        """One E-MPS step, the paper's algorithm in four stages (the effects' hooks at their points).
        Where no effect acts on the host inside the step, ``_step_in_one_launch`` runs the same
        stages in one kernel launch instead (an optimisation: tests/test_whole_step.py shows that it
        gives the same state, bit for bit)."""
        st = self.stages
        if not self.lists_hold():
            st.rebuild()  # lists for the Laplacian at r^n
        for hook in st.before_predict:
            hook()
        if self.one_launch_due():
            if self._step_in_one_launch():
                self._end_step()
                return
            # it ran stage 1 and stopped at r*, where a list outgrew the lists: stages 2 to 4 follow here
            # (the after-prediction hooks have nothing to do: none was due, or the step would not be in one launch)
        else:
            # 1. u* = u^n + dt (nu <lap u> + g), r* = r^n + dt u*: eqs. (4), (2); inflow moves, outflow removes
            self._move = st.predict(self.grid.lists)
            for hook in st.after_predict:
                hook()
        # 2. at r*: the lists, the effects acting there, number density n* (10) and pressure P (9)
        if not self.lists_hold():
            st.rebuild()
        for hook in st.at_rstar:
            if hook():  # it moved particles
                self._move = self.grid.largest_move(self.state)
                if not self.lists_hold():
                    st.rebuild()
        st.density_and_pressure(self.grid.lists)
        for hook in st.after_pressure:
            hook()
        # 3. <grad P> (3); 4. u^{n+1} = u* - dt / rho0 <grad P>, r^{n+1} = r* + dt (u^{n+1} - u*)
        self._move = st.correct(self.grid.lists)
        for hook in st.after_correct:
            if hook():  # it moved particles (rigid bodies to their new pose)
                self._move = self.grid.largest_move(self.state)
        self._end_step()

    def one_launch_due(self) -> bool:
        """True if no effect acts on the host inside the coming step (none at r* or after the
        pressure, none after the prediction in this step)."""
        return self.at_once and not any(due() for due in self.after_predict_due)

    def _step_in_one_launch(self) -> bool:
        """Stages 1 to 4 in one launch (``_whole_step``); if the lists broke at r*, one more launch
        builds them there and finishes the step (``_rebuild_and_finish``). Returns False if a list
        outgrew the lists' width at r*: then stage 1 has run and the staged path grows the lists."""
        self._move = self.stages.whole_step(self.grid.lists)
        if self._move != math.inf:
            self.whole_steps += 1
            return True
        self._move = self.stages.rebuild_and_finish(self.grid.lists)
        if self._move == math.inf:
            return False
        self.grid.builds += 1
        self.rebuilt_at_once += 1
        return True

    def _end_step(self) -> None:
        if self.guard is None:
            self._time += self._dt
        self.steps += 1
        self.fluid_steps.step()

    def _rebuild(self) -> None:
        self.grid.build_lists(self.state)
        self._move = 0.0

    def time_stages(self) -> StageTimes:
        """Time every stage of the step from now on; returns the record."""
        times = StageTimes()
        st = self.stages
        self.at_once = False  # each stage launched, and timed, on its own
        st.rebuild = times.wrap("neighbour lists (bin + build)", st.rebuild)
        st.predict = times.wrap("prediction (4), (2)", st.predict)
        st.density_and_pressure = times.wrap("number density and pressure (10), (9)", st.density_and_pressure)
        st.correct = times.wrap("pressure gradient and correction (3)", st.correct)
        for hook, where in HOST_HOOKS:
            setattr(st, hook, [times.wrap(f"{rt.name} {where}", getattr(rt, hook)) for rt in self.runtimes_with(hook)])
        return times

    def lists_hold(self) -> bool:
        """True if the neighbour lists are exact for the current positions."""
        return self._move <= self.half_skin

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
        real = self.state.numpy_real
        self._append(np.ascontiguousarray(positions, real), np.ascontiguousarray(velocities, real), kinds,
                     self.next_id)
        ids = range(self.next_id, self.next_id + count)
        self.next_id += count
        self.n_created += int(np.count_nonzero((kinds == FLUID) | (kinds == INFLOW)))
        self._move = np.inf  # new particles are in no list yet
        return ids

    @ti.kernel
    def _vacate_ids(self, lo: ti.i32, hi: ti.i32):
        for i in range(self.state.n_live[None]):
            if lo <= self.particles[i].id < hi and self.particles[i].kind != FLUID and self.particles[i].kind != INFLOW:
                self.particles[i].kind = VACANT

    def remove_walls(self, ids: range) -> None:
        """Remove the WALL and DUMMY particles with these ids (e.g. a structure being rebuilt); the
        next step rebuilds the lists."""
        self._vacate_ids(ids.start, ids.stop)
        self._move = np.inf

    @ti.kernel
    def _vacate_fluid_near(self, points: ti.types.ndarray(), radius: float) -> ti.i32:
        removed = 0
        for i in range(self.state.n_live[None]):
            if self.particles[i].kind == FLUID:
                for k in range(points.shape[0]):
                    d = self.particles[i].x - ti.math.vec2(points[k, 0], points[k, 1])
                    if d.norm() < radius and self.particles[i].kind == FLUID:
                        self.vacate(i)
                        removed += 1
        return removed

    def remove_fluid_near(self, points, radius: float) -> int:
        """Remove fluid closer than ``radius`` to any of ``points`` (counted as removed in the ledger)."""
        removed = self._vacate_fluid_near(np.ascontiguousarray(points, self.state.numpy_real), radius)
        self._move = np.inf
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

    # ---- the whole state, given to and taken from a checkpoint (tmps/output/checkpoint.py) ----

    def give_state(self, particles: dict = None) -> SolverState:
        """Everything the next step depends on: the live particles in slot order (VACANT slots
        included), the neighbour lists with the positions they were built at (so that a resumed run
        sums over the same neighbours in the same order), the counters and the effects' state.
        ``particles`` may pass an earlier snapshot instead (the lists are then rebuilt on resume)."""
        exact = particles is None
        snap = self.state.snapshot(vacant=True) if exact else particles
        n = len(snap["kind"])
        lists = None
        if exact and self.lists_hold():
            lists = {"x_ref": self.grid.x_ref.to_numpy()[:n], "count": self.grid.lists.count.to_numpy()[:n],
                     "index": self.grid.lists.rows.to_numpy()[:n]}
        counters = {"time": self.time, "steps": self.steps, "n_created": self.n_created, "next_id": self.next_id,
                    "n_removed": int(self.n_removed[None]), "n_left": int(self.grid.n_left[None]),
                    "n_nonfinite": int(self.grid.n_nonfinite[None]), "move": self._move if exact else np.inf,
                    "dt": self.dt, "fluid_particle_steps": self.fluid_particle_steps}
        return SolverState(particles=dict(snap), lists=lists, counters=counters,
                           effects={rt.name: rt.export_state() for rt in self.runtimes})

    def take_state(self, state: SolverState) -> None:
        """Continue from ``state`` (``give_state`` of a solver of the same scene)."""
        n = len(state.particles["kind"])
        if n > self.state.capacity:
            raise CapacityError(f"the checkpoint holds {n} particles, more than the capacity {self.state.capacity}")
        full = self.state.particles.to_numpy()
        for name in full:
            full[name][:n] = state.particles[name]
            full[name][n:] = -1 if name == "kind" else 0
        self.state.particles.from_numpy(full)
        self.state.n_live[None] = n
        s = state.counters
        self._time, self._dt = float(s["time"]), float(s["dt"])
        self.dt_field[None] = self._dt
        self.steps, self.n_created, self.next_id = int(s["steps"]), int(s["n_created"]), int(s["next_id"])
        self.n_removed[None], self.grid.n_left[None], self.grid.n_nonfinite[None] = (
            int(s["n_removed"]), int(s["n_left"]), int(s["n_nonfinite"]))
        self.fluid_steps.reset(s["fluid_particle_steps"])
        for rt in self.runtimes:
            rt.import_state(state.effects.get(rt.name, {}))
        if state.lists is not None:
            width = state.lists["index"].shape[1]
            if width != self.grid.lists.width:
                self.grid.grow(width)
            for field, values in ((self.grid.x_ref, state.lists["x_ref"]), (self.grid.lists.count, state.lists["count"]),
                                  (self.grid.lists.rows, state.lists["index"])):
                whole = field.to_numpy()
                whole[:n] = values
                field.from_numpy(whole)
            self.grid.pack(self.state)
            self._move = float(s["move"])
        else:
            self._move = np.inf

    # ---- measurements ----

    def counts(self) -> dict:
        kinds = self.state.snapshot()["kind"]  # VACANT slots are not particles
        return {"live": int(len(kinds)), "fluid": int(np.count_nonzero(kinds == FLUID)),
                "inflow": int(np.count_nonzero(kinds == INFLOW)),
                "wall": int(np.count_nonzero(kinds == WALL)), "dummy": int(np.count_nonzero(kinds == DUMMY)),
                "left_domain": int(self.grid.n_left[None])}
