"""Collision model (Koshizuka et al. 1998): a pair closer than alpha l0 that approaches exchanges
momentum along its line of centres with restitution e; a wall or inflow particle does not give way.
Acts at r*, after the neighbour lists are known to hold and before number density."""
from dataclasses import dataclass

import taichi as ti

from tmps.effects.base import Effect, EffectRuntime, Parameter, carried_by
from tmps.kinds import Kind

FLUID = int(Kind.FLUID)


@dataclass(frozen=True)
class Collision(Effect):
    name = "collision"
    step_order = 30
    parameters = (
        Parameter("collision", bool, False, "Koshizuka's particle collision model"),
        Parameter("collision_distance", float, 0.5, "the collision model's distance / l0", field="distance", low=0, high=1,
                  open_low=True, open_high=True),
        Parameter("restitution", float, 0.2, "the collision model's restitution coefficient", field="restitution", low=0, high=1),
    )
    distance: float = 0.5  # alpha: collision distance / l0
    restitution: float = 0.2  # e


@carried_by(Collision)
@ti.data_oriented
class CollisionRuntime(EffectRuntime):
    def __init__(self, record, solver):
        super().__init__(record, solver)
        self.acc = solver.acc
        self.radius = record.distance * solver.physics.l0
        self.restitution = float(record.restitution)
        self.shift = ti.field(float, shape=())  # largest move the collisions made in this step

    @ti.func
    def _term(self, i, j, rij, r, inv_r):
        normal = rij * inv_r
        approach = (self.particles[i].v - self.particles[j].v).dot(normal)
        kind = self.particles[j].kind
        share = ti.select(kind == FLUID, 0.5, 1.0) * (1.0 + self.restitution)
        hit = (r < self.radius) & (approach > 0.0)  # over the particles that are not DUMMY
        return ti.select(hit, -share * approach, 0.0) * normal

    @ti.kernel
    def _collide(self, lists: ti.template()) -> float:
        """Velocity changes into acc, then u* += du and r* += dt du."""
        dt = self.solver.dt_field[None]
        for i in range(self.solver.state.n_live[None]):
            if self.particles[i].kind == FLUID:
                self.acc[i] = self.solver.grid.neighbour_sum_without_dummies(lists, self.particles, i, self._term,
                                                                             ti.math.vec2(0.0))
        self.shift[None] = 0.0
        ti.loop_config(serialize=self.solver.serial)
        for i in range(self.solver.state.n_live[None]):
            if self.particles[i].kind == FLUID:
                du = self.acc[i]
                self.particles[i].v += du
                self.particles[i].x += dt * du
                ti.atomic_max(self.shift[None], dt * du.norm())
        return self.shift[None]

    def at_rstar(self) -> bool:
        return self._collide(self.solver.grid.lists) > 0.0
