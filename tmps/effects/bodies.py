"""Rigid bodies that the flow moves: blocks (rectangles) and discs, with contact between them and
with the fixed solids. A scene builds the record with ``RigidBodies.from_params(p, bodies, obstacles,
hold)``, adds its particles with ``record.place(particles)`` and names the record among its
effects; its log and release hook are probes (tmps/probes/bodies.py).

The coupling is the passively moving solid of Koshizuka, Nobe & Oka (1998) in the explicit form of
DualSPHysics' floating bodies (after Monaghan, Kos & Issa 2003): a body is a set of particles on the
lattice of spacing l0. Its outer layer is WALL particles, which carry a pressure of their own (9)
and push the water by the pressure gradient (3) and the viscous term (4) as the paper's fixed wall
particles do, with the body's velocity at their place; the next ``dummy_layers`` layers are DUMMY
particles, which complete the number density (10). The water's force and torque on a body are the
sums over its WALL particles of the reactions of (3) and (4): the same pair terms as the water's,
with the opposite sign, so that what the water gains the body loses (momentum is conserved to
round-off). The viscous reaction is summed at r^n before the prediction, the pressure reaction at
r* after the pressure, over the same pairs as the water's sums.

With ``body_pressure=surface`` (and always with the local-minimum gradient of
tmps/effects/pressure_gradient.py, whose pairs are not equal and opposite) the pressure part of
the water's force is instead the body's surface pressure: each WALL particle takes the pressure the
water within r_e implies at it (Adami, Hu & Adams 2012: tmps/effects/wall_pressure.py), carried
hydrostatically half a spacing out to its face, times the face's length it stands for (a disc's
ring shares its circumference). The water still meets the body's WALL particles through its own
terms, so momentum between water and body is then kept only as far as the pressure field and the
pairs agree. The pairs carry the lattice's shear as well as the pressure; the surface pressure
carries only the pressure (docs/bodies.md, "Remedies measured").

After the correction each body moves as a rigid body in x, y and theta (symplectic Euler), under
the water's force, its weight and the contact forces; its particles are then placed from its pose,
x = X + R(theta) offset, with velocity V + omega x (x - X), so that the body keeps its shape exactly
(to round-off). Mass and moment of inertia come from its lattice nodes and density (every node of
the shape, the deeper ones that need no particle included).

Contact (tmps/contact.py): a spring-dashpot with Coulomb friction on the bodies' shapes
(tmps/shapes.py), against each other and against the scene's fixed solids (boxes), sub-stepped
inside the fluid's dt. Because contact acts on the shapes, not on particles, friction and overlap
do not depend on the particle spacing.

Pressure in the joints: a block laid on the bed, or against another block, has no water particles
between its face and the other solid, so the particles alone would press it down with the whole
pressure on its top and no pressure under it. As for the slabs of a stilling basin (Fiorotto &
Rinaldo 1992), the water under a block is the water in its joints: on each of a rectangle's faces
that lies within ``JOINT_REACH`` l0 of another solid (a closed face), the pressure varies linearly
between its two corners. A corner on an open face takes that face's mean pressure as the water's
own pressure reaction (3) on the face's particles gives it (their force's normal component over the
face's length), carried hydrostatically (p + rho g.dx) from the face's middle to the corner (the
mean of its open faces, if both are); every other corner takes the pressure of the next corner
along a face, hydrostatically, as down a joint. The joints' pressure is thus the particles' own
measure of the pressure, as on the faces the water touches. A block on the bed in still water is thus buoyed by rho g V, and the pressure of a jet
that reaches a block's open joint lifts it from below. This force is part of the water's force (it
has no reaction on the water particles: its reaction is on the bed and the neighbouring blocks). Discs
have no joints.

With ``force_time`` > 0 the body moves under the exponential average of the water's force over that
time (its momentum then follows the water's impulse with that delay): the explicit pressure of (9)
fluctuates from step to step, by several times a block's weight on a block under a plunging jet,
and a body on its bed turns such spikes into hops (contact pushes back, nothing pulls down).

A scene may hold the bodies (``hold=True``) until ``release`` (the flume does, until the tailwater is
set and the flow steady), so that what moves them is the flow being judged, not the start-up.
"""
from dataclasses import dataclass, replace
import math
import typing

import numpy as np
import taichi as ti

from tmps.contact import Contact, cross, rotate, spin
from tmps.effects.base import Effect, EffectRuntime, Parameter, carried_by
from tmps.effects.wall_pressure import WaterPressureAt
from tmps.errors import require
from tmps.geometry import ParticleSet, dummy_layers_for
from tmps.kinds import Kind
from tmps.shapes import RECTANGLE, Body, box_body, overlap
from tmps.weights import w

FLUID, WALL, DUMMY, VACANT = int(Kind.FLUID), int(Kind.WALL), int(Kind.DUMMY), int(Kind.VACANT)
MOUTH = 0.5  # the share of a face, at each end, whose water gives the pressure at that corner (a joint's mouth)
REFERENCE_POINTS = 16  # points a face where the hydrostatic reference's R is integrated
DRAIN_GAP = 1.0  # with body_film=drain, water in a gap narrower than this many l0 is removed
JOINT_REACH = 0.5  # a face within this many l0 of another solid is closed (no water particle fits there): water only in its joints

__all__ = ["Body", "RigidBodies", "RigidBodiesRuntime"]


@dataclass(frozen=True)
class RigidBodies(Effect):
    """The scene's bodies, whose particles are the ids first_id, first_id + 1, ... body by body, in
    the order of ``Body.nodes`` (outer layers only); ``obstacles`` are the fixed solids they touch."""

    name = "bodies"
    step_order = 90  # its pressure reaction after every other effect that sets the pressure
    parameters = (
        Parameter("body_friction", float, 0.6, "the bodies' Coulomb friction coefficient", field="friction", low=0,
                  high=2),
        Parameter("body_restitution", float, 0.2, "the bodies' restitution coefficient", field="restitution", low=0,
                  high=1, open_low=True),
        Parameter("body_overlap", float, 0.01, "the contacts' allowed overlap under ten times a body's weight, in l0",
                  field="overlap", low=0, high=0.5, open_low=True),
        Parameter("body_pressure", str, "pairs", "the water's pressure force on a body: pairs (the reactions of (3)) or "
                  "surface (its surface pressure, extrapolated from the water; always with pressure_gradient="
                  "local_minimum)", field="pressure_force", choices=("pairs", "surface")),
        Parameter("body_film", str, "keep", "water between a body's face and another solid closer than l0: keep "
                  "(its particles stay, a film no contact reaches) or drain (they are removed and counted, and a "
                  "face within l0 of a solid is closed: its water is the joints')", field="film",
                  choices=("keep", "drain")),
        Parameter("body_force_time", float, 0.0, "the water's force on a body, averaged (exponentially) over this "
                  "time [s]: 0, the force of each step", field="force_time", low=0, high=1),
    )
    bodies: tuple = ()
    obstacles: tuple = ()  # tmps.geometry.Box
    first_id: int = 0
    l0: float = 0.005
    layers: int = 3  # WALL layer and dummy layers
    friction: float = 0.6
    restitution: float = 0.2
    overlap: float = 0.01
    force_time: float = 0.0
    pressure_force: str = "pairs"
    film: str = "keep"
    hold: bool = False  # held in place until the runtime's release()

    @classmethod
    def from_params(cls, p, bodies=(), obstacles=(), hold: bool = False) -> typing.Optional["RigidBodies"]:
        """The record of ``bodies`` (tmps.shapes.Body) in a scene of parameters ``p``: its spacing l0,
        its dummy layers (from r_e / l0) and the body_* parameters above; ``obstacles`` (tmps.geometry
        Box) are the fixed solids they touch, ``hold`` keeps them in place until the runtime's
        ``release``. None without bodies (a scene's parameters alone name none). Bad bodies (too
        small, of no density, overlapping a solid or each other) are an InputError naming the body."""
        bodies = tuple(bodies)
        if not bodies:
            return None
        l0 = p.l0
        for k, body in enumerate(bodies):
            body.check(l0, f"body {k}")
            for box in obstacles:
                require(not overlap(body, box_body(box), 1e-9 * l0), f"body {k}", body, f"overlaps a fixed solid ({box})")
            for other in range(k):
                require(not overlap(body, bodies[other], 1e-9 * l0), f"body {k}", body, f"overlaps body {other}")
        return cls(bodies=bodies, obstacles=tuple(obstacles), l0=l0, layers=1 + dummy_layers_for(p.re_over_l0),
                   hold=hold, **{q.field: getattr(p, q.name) for q in cls.parameters})

    def place(self, particles: ParticleSet):
        """The scene's ``particles`` with each body's particles appended and the water in the way
        removed; the record with its first particle id; how many water particles were removed."""
        fluid = (particles.kinds == Kind.FLUID) | (particles.kinds == Kind.INFLOW)
        keep = np.ones(len(particles), bool)
        positions, kinds, velocities = [], [], []
        for body in self.bodies:
            offsets, body_kinds = self.particles_of(body)
            world = np.array([body.x, body.y]) + offsets @ body.rotation().T
            keep &= ~(fluid & body.contains(particles.positions, margin=0.25 * self.l0))
            positions.append(world)
            kinds.append(body_kinds)
            arm = world - [body.x, body.y]
            velocities.append(np.stack([body.u - body.omega * arm[:, 1], body.v + body.omega * arm[:, 0]], -1))
        removed = int(np.count_nonzero(~keep))
        base = int(np.count_nonzero(keep))
        out = ParticleSet(np.concatenate([particles.positions[keep]] + positions),
                          np.concatenate([particles.velocities[keep]] + velocities),
                          np.concatenate([particles.kinds[keep]] + kinds).astype(np.int32))
        return out, replace(self, first_id=base), removed

    def grid_options(self) -> dict:
        return {"moving_walls": True}  # the bodies' WALL and DUMMY particles move: the lists must see it

    def particles_of(self, body: Body):
        """A body's particles: offsets in its frame and kinds (the outer ``layers`` layers of its nodes)."""
        offsets, depth = body.nodes(self.l0)
        keep = depth <= self.layers
        kinds = np.where(depth[keep] == 1, Kind.WALL, Kind.DUMMY).astype(np.int32)
        return offsets[keep], kinds

    def particle_ids(self) -> tuple:
        """The bodies' particle ids, [first, end)."""
        return self.first_id, self.first_id + sum(len(self.particles_of(body)[0]) for body in self.bodies)

    def owners(self) -> np.ndarray:
        """The body of each body particle, in id order."""
        return np.concatenate([np.full(len(self.particles_of(body)[0]), b, np.int32) for b, body in enumerate(self.bodies)])

    def faces_of(self, body: Body) -> tuple:
        """Per particle of ``particles_of``, a bit mask of the rectangle's faces it lies on (bit e:
        face e, from vertex e to e + 1: bottom, right, top, left; 0 for a disc's), and a bit mask of
        the faces' ends (MOUTH of the face at each corner): bit 2e, the end of face e at vertex e;
        bit 2e + 1, at vertex e + 1."""
        offsets, kinds = self.particles_of(body)
        mask = np.zeros(len(offsets), np.int32)
        if body.shape != "rectangle":
            return mask, mask.copy()
        hx, hy = body.half
        edge = 0.5 * self.l0 + 1e-6 * self.l0
        on = kinds == Kind.WALL
        for e, hit in enumerate((offsets[:, 1] < -hy + edge, offsets[:, 0] > hx - edge, offsets[:, 1] > hy - edge,
                                 offsets[:, 0] < -hx + edge)):
            mask |= np.where(on & hit, 1 << e, 0).astype(np.int32)
        along = (offsets[:, 0] / hx, offsets[:, 1] / hy, -offsets[:, 0] / hx, -offsets[:, 1] / hy)  # -1 at vertex e, +1 at e + 1
        ends = np.zeros(len(offsets), np.int32)
        for e, t in enumerate(along):
            ends |= np.where(t < -(1.0 - 2.0 * MOUTH), 1 << (2 * e), 0).astype(np.int32)
            ends |= np.where(t > 1.0 - 2.0 * MOUTH, 1 << (2 * e + 1), 0).astype(np.int32)
        return mask, ends

    def surface_of(self, body: Body) -> tuple:
        """Per particle of ``particles_of``, in the body's frame, the surface it stands for: its
        length times the outward normal, summed over its faces (A = l0 sum_e n_e; a corner has two),
        and the hydrostatic offset from the particle to those faces, half a spacing outward
        (B = l0^2 / 2 sum_e n_e n_e^T, as bxx, bxy, byy): its pressure force is -P A - rho B g. A
        disc's ring shares the circumference equally among its WALL particles, radially."""
        offsets, kinds = self.particles_of(body)
        area, offset = np.zeros((len(offsets), 2)), np.zeros((len(offsets), 3))
        on = kinds == Kind.WALL
        if body.shape == "rectangle":
            faces, _ = self.faces_of(body)
            for e, n in enumerate(((0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0))):
                hit = (faces & (1 << e)) != 0
                area[hit] += self.l0 * np.array(n)
                offset[hit] += 0.5 * self.l0 ** 2 * np.array([n[0] * n[0], n[0] * n[1], n[1] * n[1]])
        else:
            n = offsets[on] / np.linalg.norm(offsets[on], axis=1, keepdims=True)
            length = 2.0 * np.pi * body.radius / max(int(np.count_nonzero(on)), 1)
            area[on] = length * n
            offset[on] = 0.5 * length * self.l0 * np.stack([n[:, 0] ** 2, n[:, 0] * n[:, 1], n[:, 1] ** 2], -1)
        return area, offset

    def mass_and_inertia(self, body: Body) -> tuple:
        """Mass and moment of inertia about the centre per unit width, from every node of the shape."""
        offsets, _ = body.nodes(self.l0)
        m = body.density * self.l0 ** 2
        return m * len(offsets), m * float(np.sum(offsets ** 2) + len(offsets) * self.l0 ** 2 / 6.0)



@ti.func
def _face_normal(e: ti.template()):
    """The outward normal of a rectangle's face e (from vertex e to e + 1) in the body's frame."""
    return ti.math.vec2(ti.static((0.0, 1.0, 0.0, -1.0)[e]), ti.static((-1.0, 0.0, 1.0, 0.0)[e]))



@carried_by(RigidBodies)
@ti.data_oriented
class RigidBodiesRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        ph = solver.physics
        bodies = record.bodies
        self.n_bodies = nb = len(bodies)
        offsets, faces, ranges = [], [], np.zeros((max(nb, 1), 2), np.int32)
        for b, body in enumerate(bodies):
            o, _ = record.particles_of(body)
            ranges[b] = (sum(len(x) for x in offsets), len(o))
            faces.append(record.faces_of(body))
            offsets.append(o)
        offsets = np.concatenate(offsets) if offsets else np.zeros((0, 2))
        self.n_particles = npart = len(offsets)
        self.first_id = int(record.first_id)
        masses = [record.mass_and_inertia(body) for body in bodies]
        real = solver.state.numpy_real
        g_ref = math.hypot(*solver.g) if solver.gravity else 0.0
        # the bodies' poses and velocities, with the fixed solids as shapes of infinite mass, and the
        # contact between them (tmps/contact.py)
        self.contact = Contact(list(bodies) + [box_body(box) for box in record.obstacles], masses,
                               record.overlap * record.l0, record.restitution, record.friction, g_ref, real)
        self.force_time = float(record.force_time)
        vec = ti.math.vec2
        self.f_fluid = vec.field(shape=nb)  # the water's force of this step: viscous (4) and pressure (3) reactions
        self.t_fluid = ti.field(float, shape=nb)
        self.f_viscous = vec.field(shape=nb)
        self.t_viscous = ti.field(float, shape=nb)
        self.f_moving = vec.field(shape=nb)  # the water's force and torque that move the body (force_time's average)
        self.t_moving = ti.field(float, shape=nb)
        self.f_joints = vec.field(shape=nb)  # the part of f_fluid from the water in the joints
        self.t_joints = ti.field(float, shape=nb)
        self.closed = ti.field(ti.i32, shape=nb)  # bit e: face e of the rectangle is closed by another solid
        self.range = ti.field(ti.i32, shape=(max(nb, 1), 2))  # each body's first particle (in body numbering) and count
        self.free = ti.field(ti.i32, shape=())  # 0 while held
        self.f_contact = vec.field(shape=nb)  # contact force and torque, the mean over the step's sub-steps
        self.t_contact = ti.field(float, shape=nb)
        self.offset = vec.field(shape=max(npart, 1))
        self.owner = ti.field(ti.i32, shape=max(npart, 1))
        self.slot = ti.field(ti.i32, shape=max(npart, 1))  # the particle slot of body particle k
        self.force = vec.field(shape=max(npart, 1))  # each WALL particle's reaction of one pass
        self.faces = ti.field(ti.i32, shape=max(npart, 1))  # bit e: the particle lies on face e of its rectangle
        self.ends = ti.field(ti.i32, shape=max(npart, 1))  # bit 2e (2e + 1): in the end of face e at vertex e (e + 1)
        # with a pressure gradient whose pairs are not equal and opposite, the bodies' pressure force is
        # their surface pressure (the record's surface_of), from the water around each WALL particle
        self.surface_pressure = record.pressure_force == "surface" or not solver.pairs_equal_and_opposite
        require(not (self.surface_pressure and solver.reference is not None), "body_pressure", record.pressure_force,
                "with pressure_gradient=hydrostatic_reference a body's pressure force is the pairs' (P - R) and R's: "
                "must be pairs")
        if self.surface_pressure:
            self.area = vec.field(shape=max(npart, 1))
            self.area_offset = ti.Vector.field(3, float, shape=max(npart, 1))
            self.water_pressure = WaterPressureAt(solver)
        self._slots_at = None  # the list build the slots were found after
        # filled into the fields on first use, after every field of the run is allocated
        self._tables = {"range": ranges, "free": np.array(0 if record.hold else 1, np.int32)}
        if npart:
            self._tables.update(offset=offsets.astype(real), owner=record.owners(),
                                faces=np.concatenate([m for m, _ in faces]).astype(np.int32),
                                ends=np.concatenate([h for _, h in faces]).astype(np.int32))
            if self.surface_pressure:
                surfaces = [record.surface_of(body) for body in bodies]
                self._tables.update(area=np.concatenate([a for a, _ in surfaces]).astype(real),
                                    area_offset=np.concatenate([o for _, o in surfaces]).astype(real))
        self.g = tuple(float(a) for a in solver.g) if solver.gravity else (0.0, 0.0)
        self.viscous = solver.viscosity and not solver.free_slip
        self.mass_of_water = ph.rho * ph.l0 ** 2  # a particle's mass per unit width
        self.rho = ph.rho
        self.serial = solver.serial
        self.drain = record.film == "drain"
        self.joint_reach = (DRAIN_GAP if self.drain else JOINT_REACH) * record.l0
        self.drain_gap = DRAIN_GAP * record.l0
        if not self.drain:
            self.predict_particle = None  # the solver compiles no film drain into its prediction
        self.has_reference = solver.reference is not None
        if self.has_reference:
            solver.reference.bodies = self  # it counts the cells inside a body as full
        self.released_at = None if record.hold else 0.0  # [s]
        self.steps = 0

    # ---- the body particles' slots (the lists' builds reorder the particles) ----

    @ti.func
    def slot_loops(self, go):
        ti.loop_config(serialize=self.serial)  # light loops: serial on CPUs (tmps.runtime)
        for i in range(ti.select(go, self.solver.state.n_live[None], 0)):
            k = self.particles[i].id - self.first_id
            kind = self.particles[i].kind
            if 0 <= k < self.n_particles and (kind == WALL or kind == DUMMY):
                self.slot[k] = i

    @ti.kernel
    def _find_slots(self):
        self.slot_loops(True)

    def _load(self) -> None:
        """The bodies' tables and initial poses into their fields, once."""
        self.contact.load()
        if self._tables is not None:
            for name, values in self._tables.items():
                if name == "free":
                    self.free[None] = int(values)
                else:
                    getattr(self, name).from_numpy(values)
            self._tables = None

    def _slots(self) -> None:
        self._load()
        if self._slots_at != self.solver.grid.builds:
            self._find_slots()
            self._slots_at = self.solver.grid.builds

    # ---- the water's force: the reactions of (4) and (3) ----

    @ti.func
    def _viscous_term(self, i, j, rij, r, inv_r):
        term = ti.math.vec2(0.0)
        if self.particles[j].kind == FLUID:
            term = w(r, inv_r, self.solver.re) * (self.particles[j].v - self.particles[i].v)
            if ti.static(self.solver.viscous_pairs):
                term *= self.solver.pair_viscosity.pair_viscosity(j, i)  # the water particle's pair, as in (4)
            else:
                term *= self.solver.nu
        return term

    @ti.func
    def _pressure_term(self, i, j, rij, r, inv_r):
        term = ti.math.vec2(0.0)
        if self.particles[j].kind == FLUID:
            term = self.solver.pressure_gradient_term(i, j, rij, r, inv_r)
        return term

    @ti.func
    def _react(self, lists: ti.template(), pressure: ti.template(), forces: ti.template(), torques: ti.template(), go):
        """Each body WALL particle's reaction to the water (pressure: of (3); else of (4)), summed per
        body in a fixed order (serially), so that runs repeat bit for bit."""
        ti.loop_config(serialize=self.serial)  # light loops: serial on CPUs (tmps.runtime)
        for k in range(ti.select(go, self.n_particles, 0)):
            i = self.slot[k]
            f = ti.math.vec2(0.0)
            if self.particles[i].kind == WALL:
                if ti.static(pressure and self.surface_pressure):
                    # -P A - rho B g, A and B turned into the world's frame (surface_of)
                    b = self.owner[k]
                    co, sn = ti.cos(self.contact.theta[b]), ti.sin(self.contact.theta[b])
                    turn = ti.Matrix([[co, -sn], [sn, co]])
                    o = self.area_offset[k]
                    offset = turn @ ti.Matrix([[o[0], o[1]], [o[1], o[2]]]) @ turn.transpose()
                    f = -self.water_pressure.at(lists, i) * (turn @ self.area[k]) - self.rho * (offset @ ti.math.vec2(self.g))
                elif ti.static(pressure):
                    s = self.solver.grid.neighbour_sum_without_dummies(lists, self.particles, i, self._pressure_term,
                                                                       ti.math.vec2(0.0))
                    f = -(self.mass_of_water / self.solver.rho0) * self.solver.grad_coeff * s  # the water gains the opposite
                else:
                    s = self.solver.grid.neighbour_sum_without_dummies(lists, self.particles, i, self._viscous_term,
                                                                       ti.math.vec2(0.0))
                    f = self.mass_of_water * self.solver.lap_coeff * s  # the water gains m lap_coeff nu w (v_body - v_water)
            self.force[k] = f
        ti.loop_config(serialize=self.serial)  # light loops: serial on CPUs (tmps.runtime)
        for b in range(ti.select(go, self.n_bodies, 0)):
            forces[b] = ti.math.vec2(0.0)
            torques[b] = 0.0
        ti.loop_config(serialize=True)
        for k in range(ti.select(go, self.n_particles, 0)):
            b = self.owner[k]
            forces[b] += self.force[k]
            torques[b] += cross(self.particles[self.slot[k]].x - self.contact.x[b], self.force[k])

    # ---- in the step: inside the solver's one-launch step (in_step), or as kernels of their own ----

    in_step = True

    @ti.func
    def viscous_loops(self, lists: ti.template()):
        """Before the prediction, at r^n: the viscous reaction (4)."""
        if ti.static(self.viscous):
            self._react(lists, False, self.f_viscous, self.t_viscous, True)

    @ti.func
    def pressure_loops(self, lists: ti.template(), go):
        """After the pressure, at r*: the pressure reaction (3), the joints' pressure, the viscous reaction added."""
        self._react(lists, True, self.f_fluid, self.t_fluid, go)
        self._joints_and_viscous(lists, go)
        if ti.static(self.has_reference):
            self._reference_force(go)

    @ti.func
    def motion_loops(self, go):
        """After the correction: the bodies moved over the step and their particles placed; returns
        the largest move of a body particle since the lists were built."""
        self._advance(go)
        return self._place(go)

    @ti.kernel
    def _viscous_kernel(self, lists: ti.template()):
        self.viscous_loops(lists)

    @ti.kernel
    def _pressure_kernel(self, lists: ti.template()):
        self.pressure_loops(lists, True)

    @ti.kernel
    def _motion_kernel(self) -> float:
        return self.motion_loops(True)

    def before_predict(self) -> None:
        self._slots()
        if not self.solver.one_launch_due():  # else the one-launch step runs viscous_loops
            self._viscous_kernel(self.solver.grid.lists)

    def after_pressure(self) -> None:
        self._slots()
        self._pressure_kernel(self.solver.grid.lists)

    # ---- a film under a body (body_film=drain) ----

    @ti.func
    def predict_particle(self, i, kind, dt):
        """With body_film=drain: a water particle at r* in a gap narrower than DRAIN_GAP l0 between a
        rectangle's face and another solid is removed (the solver's ledger counts it): no particle
        fits there, and one that stays carries the body on a film that no contact or friction reaches."""
        if kind == FLUID:
            x = self.particles[i].x
            for b in range(self.n_bodies):
                if self.contact.shape[b] == RECTANGLE and (x - self.contact.x[b]).norm() < self.contact.half[b].norm() + self.drain_gap:
                    co, sn = ti.cos(self.contact.theta[b]), ti.sin(self.contact.theta[b])
                    local = rotate(x - self.contact.x[b], co, -sn)
                    half = self.contact.half[b]
                    for e in ti.static(range(4)):
                        n = _face_normal(e)
                        along = ti.abs(local.dot(ti.math.vec2(n.y, -n.x)))  # along the face, from its middle
                        span = ti.select(n.x == 0.0, half.x, half.y)
                        depth = ti.select(n.x == 0.0, half.y, half.x)
                        out = local.dot(n) - depth  # beyond the face, along its normal
                        if 0.0 <= out < self.drain_gap and along <= span:
                            if self._inside_other(b, x + (self.drain_gap - out) * rotate(n, co, sn)):
                                if self.particles[i].kind == FLUID:
                                    self.solver.vacate(i)

    # ---- the water in the joints ----

    @ti.func
    def _inside_other(self, b, q):
        """True if point q lies inside a shape other than body b."""
        inside = False
        for s in range(self.contact.n_shapes):
            if s != b and (q - self.contact.x[s]).norm() <= self.contact.half[s].norm():  # inside its bounding circle
                if self.contact.shape[s] == RECTANGLE:
                    into, _, _ = self.contact.into_rectangle(q, s)
                    if into:
                        inside = True
                elif (q - self.contact.x[s]).norm() < self.contact.half[s].x:
                    inside = True
        return inside

    @ti.func
    def _joints_and_viscous(self, lists: ti.template(), go):
        """The water's force in each rectangle's closed faces (the module's docstring), added to the
        water's force with the viscous reaction of before_predict."""
        ti.loop_config(serialize=self.serial)  # light loops: serial on CPUs (tmps.runtime)
        for b in range(ti.select(go, self.n_bodies, 0)):
            f, torque = ti.math.vec2(0.0), 0.0
            if self.contact.shape[b] == RECTANGLE:
                p = ti.Vector([0.0, 0.0, 0.0, 0.0])
                known = ti.Vector([0, 0, 0, 0])
                corner = ti.Matrix([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
                closed = ti.Vector([0, 0, 0, 0])  # faces: vertex v to v + 1
                co, sn = ti.cos(self.contact.theta[b]), ti.sin(self.contact.theta[b])
                for e in ti.static(range(4)):
                    a, c = self.contact.corner(b, e), self.contact.corner(b, (e + 1) % 4)
                    normal = rotate(_face_normal(e), co, sn)
                    if self._inside_other(b, 0.5 * (a + c) + self.joint_reach * normal):
                        closed[e] = 1
                self.closed[b] = closed[0] | (closed[1] << 1) | (closed[2] << 2) | (closed[3] << 3)
                # the water's pressure reaction (3) on each end of each face: row 2e the end at vertex e,
                # row 2e + 1 the end at vertex e + 1
                end_force = ti.Matrix([[0.0, 0.0] for _ in ti.static(range(8))])
                end_count = ti.Vector([0 for _ in ti.static(range(8))])
                first, count = self.range[b, 0], self.range[b, 1]
                for k in range(first, first + count):
                    for h in ti.static(range(8)):
                        if self.faces[k] & (1 << (h // 2)) and self.ends[k] & (1 << h):
                            end_force[h, 0] += self.force[k].x
                            end_force[h, 1] += self.force[k].y
                            end_count[h] += 1
                for v in ti.static(range(4)):
                    x = self.contact.corner(b, v)
                    corner[v, 0], corner[v, 1] = x.x, x.y
                for v in ti.static(range(4)):
                    # a corner on an open face the water touches takes the mean pressure of that face's
                    # end at the corner (the joint's mouth), carried from the end's middle to the corner
                    total, faces_open = 0.0, 0
                    for e, h in ti.static(((v, 2 * v), ((v + 3) % 4, 2 * ((v + 3) % 4) + 1))):
                        push = ti.math.vec2(end_force[h, 0], end_force[h, 1])
                        if closed[e] == 0 and push.norm() > 0.0:
                            a, c = self.contact.corner(b, e), self.contact.corner(b, (e + 1) % 4)
                            normal = rotate(_face_normal(e), co, sn)
                            x = ti.math.vec2(corner[v, 0], corner[v, 1])
                            middle = x + MOUTH * (0.5 * (a + c) - x)  # the end's middle
                            length = end_count[h] * self.record.l0  # the end's particles' share of the face
                            if ti.static(self.has_reference):  # the pairs carry P - R: R is added where it is
                                rp, _ = self.solver.reference.at(x)
                                total += -push.dot(normal) / length + rp
                            else:
                                total += -push.dot(normal) / length + self.rho * ti.math.vec2(self.g).dot(x - middle)
                            faces_open += 1
                    if faces_open > 0:
                        p[v], known[v] = total / faces_open, 1
                for _ in ti.static(range(2)):  # down the joints: a corner without water from its face's other end
                    for e in ti.static(range(4)):
                        a, c = ti.static(e, (e + 1) % 4)
                        xa = ti.math.vec2(corner[a, 0], corner[a, 1])
                        xc = ti.math.vec2(corner[c, 0], corner[c, 1])
                        down = self.rho * ti.math.vec2(self.g).dot(xc - xa)  # p(xc) - p(xa) in still water
                        if known[a] == 1 and known[c] == 0:
                            p[c], known[c] = p[a] + down, 1
                        elif known[c] == 1 and known[a] == 0:
                            p[a], known[a] = p[c] - down, 1
                for e in ti.static(range(4)):
                    a, c = ti.static(e, (e + 1) % 4)
                    if closed[e] == 1 and known[a] == 1 and known[c] == 1:
                        pa, pc = ti.max(p[a], 0.0), ti.max(p[c], 0.0)
                        xa = ti.math.vec2(corner[a, 0], corner[a, 1])
                        xc = ti.math.vec2(corner[c, 0], corner[c, 1])
                        normal = rotate(_face_normal(e), co, sn)
                        force = -(xc - xa).norm() * 0.5 * (pa + pc) * normal
                        at = 0.5
                        if pa + pc > 0.0:
                            at = (pa + 2.0 * pc) / (3.0 * (pa + pc))  # the centre of a linear pressure
                        f += force
                        torque += cross(xa + at * (xc - xa) - self.contact.x[b], force)
            self.f_joints[b] = f
            self.t_joints[b] = torque
            self.f_fluid[b] += f
            self.t_fluid[b] += torque
            if ti.static(self.viscous):
                self.f_fluid[b] += self.f_viscous[b]
                self.t_fluid[b] += self.t_viscous[b]

    @ti.func
    def _reference_force(self, go):
        """With the hydrostatic reference (tmps/effects/hydrostatic_reference.py): -integral of R n over
        each body's faces that the water touches (a closed face's water is the joints'), by the
        midpoint rule on REFERENCE_POINTS segments a face (a disc: on its ring)."""
        ti.loop_config(serialize=self.serial)  # light loops: serial on CPUs (tmps.runtime)
        for b in range(ti.select(go, self.n_bodies, 0)):
            f, torque = ti.math.vec2(0.0), 0.0
            if self.contact.shape[b] == RECTANGLE:
                co, sn = ti.cos(self.contact.theta[b]), ti.sin(self.contact.theta[b])
                for e in ti.static(range(4)):
                    if self.closed[b] & (1 << e) == 0:
                        a, c = self.contact.corner(b, e), self.contact.corner(b, (e + 1) % 4)
                        normal = rotate(_face_normal(e), co, sn)
                        ds = (c - a).norm() / REFERENCE_POINTS
                        for s in range(REFERENCE_POINTS):
                            q = a + (s + 0.5) / REFERENCE_POINTS * (c - a)
                            rp, _ = self.solver.reference.at(q)
                            df = -rp * ds * normal
                            f += df
                            torque += cross(q - self.contact.x[b], df)
            else:
                radius = self.contact.half[b].x
                ds = 2.0 * math.pi * radius / (4 * REFERENCE_POINTS)
                for s in range(4 * REFERENCE_POINTS):
                    angle = 2.0 * math.pi * (s + 0.5) / (4 * REFERENCE_POINTS)
                    normal = ti.math.vec2(ti.cos(angle), ti.sin(angle))
                    rp, _ = self.solver.reference.at(self.contact.x[b] + radius * normal)
                    f += -rp * ds * normal  # radial: no torque
            self.f_fluid[b] += f
            self.t_fluid[b] += torque

    # ---- contact and the bodies' motion ----

    @ti.func
    def _advance(self, go):
        """The bodies' motion over the step just taken, in sub-steps of at most h_max: contact
        forces, then V, omega, X, theta by symplectic Euler; the contact force's mean over them."""
        dt = self.solver.dt_field[None]
        n_sub = ti.max(1, ti.cast(ti.ceil(dt / self.contact.substep_max()), ti.i32))
        h = dt / n_sub
        keep = 0.0  # the share of the force's average that stays from the step before
        if ti.static(self.force_time > 0):
            keep = ti.exp(-dt / self.force_time)
        ti.loop_config(serialize=self.serial)
        for b in range(ti.select(go, self.n_bodies, 0)):
            self.f_moving[b] = keep * self.f_moving[b] + (1.0 - keep) * self.f_fluid[b]
            self.t_moving[b] = keep * self.t_moving[b] + (1.0 - keep) * self.t_fluid[b]
        ti.loop_config(serialize=self.serial)  # light loops: serial on CPUs (tmps.runtime)
        for b in range(ti.select(go, self.n_bodies, 0)):
            self.f_contact[b] = ti.math.vec2(0.0)
            self.t_contact[b] = 0.0
        ti.loop_config(serialize=True)
        for _ in range(ti.select(go, n_sub, 0)):
            self.contact.forces(h)
            for b in range(self.n_bodies):
                acc = (self.f_moving[b] + self.contact.f_sub[b]) * self.contact.inv_mass[b] + ti.math.vec2(self.g)
                if self.free[None] == 0:  # held: the forces are measured, the body stays
                    acc, self.contact.v[b], self.contact.omega[b] = ti.math.vec2(0.0), ti.math.vec2(0.0), 0.0
                self.contact.v[b] += h * acc
                self.contact.omega[b] += h * (self.t_moving[b] + self.contact.t_sub[b]) * self.contact.inv_inertia[b] * self.free[None]
                self.contact.x[b] += h * self.contact.v[b]
                self.contact.theta[b] += h * self.contact.omega[b]
                self.f_contact[b] += self.contact.f_sub[b] / n_sub
                self.t_contact[b] += self.contact.t_sub[b] / n_sub

    @ti.func
    def _place(self, go):
        """Each body particle from its body's pose: x = X + R offset, v = V + omega x (x - X).
        Returns the largest move of a body particle since the lists were built."""
        moved = 0.0
        ti.loop_config(serialize=self.serial)  # light loops: serial on CPUs (tmps.runtime)
        for k in range(ti.select(go, self.n_particles, 0)):
            b, i = self.owner[k], self.slot[k]
            r = rotate(self.offset[k], ti.cos(self.contact.theta[b]), ti.sin(self.contact.theta[b]))
            self.particles[i].x = self.contact.x[b] + r
            self.particles[i].v = self.contact.v[b] + spin(self.contact.omega[b], r)
            ti.atomic_max(moved, self.solver.grid.move_of(self.particles, i))
        return moved

    def after_correct(self) -> bool:
        self._slots()
        self._motion_kernel()
        return True

    # ---- for the run around the step ----

    def release(self, t: float) -> None:
        """Let held bodies move from time t on."""
        self._load()
        if self.released_at is None:
            self.free[None] = 1
            self.released_at = float(t)

    def state(self) -> dict:
        """Each body's pose, velocity and the forces of the last step, as numpy arrays."""
        self._load()
        nb = self.n_bodies
        return {"x": self.contact.x.to_numpy()[:nb], "theta": self.contact.theta.to_numpy()[:nb], "v": self.contact.v.to_numpy()[:nb],
                "omega": self.contact.omega.to_numpy()[:nb], "f_fluid": self.f_fluid.to_numpy(),
                "t_fluid": self.t_fluid.to_numpy(), "f_contact": self.f_contact.to_numpy(),
                "t_contact": self.t_contact.to_numpy(), "f_joints": self.f_joints.to_numpy()}

    def export_state(self) -> dict:
        self._load()
        return {"x": self.contact.x.to_numpy(), "theta": self.contact.theta.to_numpy(), "v": self.contact.v.to_numpy(),
                "omega": self.contact.omega.to_numpy(), "xi": self.contact.xi.to_numpy(), "f_fluid": self.f_fluid.to_numpy(),
                "t_fluid": self.t_fluid.to_numpy(), "f_contact": self.f_contact.to_numpy(),
                "t_contact": self.t_contact.to_numpy(), "largest_overlap": np.array(self.contact.largest_overlap[None]),
                "f_joints": self.f_joints.to_numpy(), "t_joints": self.t_joints.to_numpy(),
                "f_moving": self.f_moving.to_numpy(), "t_moving": self.t_moving.to_numpy(), "free": np.array(self.free[None]),
                "released_at": np.array(np.nan if self.released_at is None else self.released_at)}

    def import_state(self, data: dict) -> None:
        self._load()
        if not data:
            return
        for name in ("x", "theta", "v", "omega", "xi"):
            getattr(self.contact, name).from_numpy(np.asarray(data[name]))
        for name in ("f_fluid", "t_fluid", "f_contact", "t_contact", "f_joints", "t_joints", "f_moving", "t_moving"):
            getattr(self, name).from_numpy(np.asarray(data[name]))
        self.contact.largest_overlap[None] = float(data["largest_overlap"])
        self.free[None] = int(data["free"])
        released = float(data["released_at"])
        self.released_at = None if math.isnan(released) else released
        self._slots_at = None

    def figures(self) -> dict:
        s = self.state()
        return {"bodies_count": self.n_bodies, "bodies_contact_stiffness_N_per_m2": self.contact.k_n,
                "bodies_contact_substep_max_s": self.contact.h_max,
                "bodies_largest_overlap_over_l0": float(self.contact.largest_overlap[None]) / self.record.l0,
                "bodies_final_x_m": s["x"].tolist(), "bodies_final_theta_rad": s["theta"].tolist()}

