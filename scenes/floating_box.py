"""A rigid box (or disc) in still water in a closed tank: it floats at its draft, sinks or stays put.

The body is a rigid-body effect (tmps/effects/bodies.py): the water's pressure and viscous forces
move it, it touches the tank's floor and walls by contact. A box of density rho_b floats with its
draft rho_b / rho_water of its height; a box heavier than the water rests on the floor. Writes
bodies.csv (the body's pose, velocity and forces over time) and gauges.csv (the water level at
15% and 85% of the tank's width).
"""
from dataclasses import dataclass

from tmps.effects.bodies import RigidBodies
from tmps.errors import require
from tmps.flume.gauges import Gauges, flat_bed
from tmps.geometry import Box, lattice_particles, open_tank
from tmps.probes.bodies import BodyLog, ReleaseAt
from tmps.scene import Physics, Scene, SceneParams
from tmps.shapes import Body


@dataclass(frozen=True)
class Params(SceneParams):
    depth: float = 0.16  # water depth [m]
    width: float = 0.32  # tank width [m]
    wall_height: float = 0.3  # [m]
    body_shape: str = "rectangle"  # rectangle or disc
    body_width: float = 0.08  # [m]
    body_height: float = 0.04  # [m]
    body_radius: float = 0.03  # [m], for a disc
    body_density: float = 500.0  # [kg/m^3]
    body_x: float = 0.16  # centre [m]
    body_y: float = 0.16  # centre [m]; default: floating with its top half out
    body_angle: float = 0.0  # [rad]
    body_hold: float = 0.0  # the body is held where it was put until then [s] (0: free from the start)
    t_end: float = 2.0
    speed_max: float = 0.3

    def __post_init__(self):
        super().__post_init__()
        require(self.depth >= 2 * self.l0, "depth", self.depth, f"water depth must be >= 2 l0 = {2 * self.l0} m")
        require(self.width >= 4 * self.l0, "width", self.width, f"tank width must be >= 4 l0 = {4 * self.l0} m")
        require(self.wall_height > self.depth, "wall_height", self.wall_height, "must be above the water")
        require(0.0 <= self.body_hold < self.t_end, "body_hold", self.body_hold, f"must be in [0, t_end = {self.t_end}) s")

    def body(self) -> Body:
        return Body(self.body_shape, self.body_density, self.body_x, self.body_y, width=self.body_width,
                    height=self.body_height, radius=self.body_radius, angle=self.body_angle)


def build(p: Params) -> Scene:
    physics = Physics.from_params(p, u_max=(2 * p.g * p.depth) ** 0.5)
    t = physics.wall_thickness
    solids = open_tank(p.width, p.wall_height, t)
    bounds = Box(-t, -t, p.width + t, p.wall_height)
    water = lattice_particles(p.l0, p.re_over_l0, bounds, [Box(0.0, 0.0, p.width, p.depth)], solids)
    particles, bodies, displaced = RigidBodies.from_params(p, [p.body()], solids, hold=p.body_hold > 0).place(water)
    release = (ReleaseAt(p.body_hold),) if p.body_hold > 0 else ()
    return Scene(name="floating_box", params=p, physics=physics, effects=p.effects(bodies), particles=particles,
                 domain=Box(bounds.x0 - 2 * p.l0, bounds.y0 - 2 * p.l0, bounds.x1 + 2 * p.l0, bounds.y1 + 0.3),
                 view=bounds, solids=tuple(solids), fluid_removed_at_start=displaced,
                 probes=(BodyLog(), Gauges([0.15 * p.width, 0.85 * p.width], [], physics, bed_at=flat_bed)) + release)
