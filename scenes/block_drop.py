"""A block of water dropped onto a pool in a closed tank: impact, splash, and the energy budget.

A hard case for stability (issue: hard cases stay stable); asks for collisions and the time-step
guard by default.
"""
from dataclasses import dataclass

from tmps.errors import require
from tmps.geometry import Box, lattice_particles, open_tank
from tmps.scene import Physics, Scene, SceneParams


@dataclass(frozen=True)
class Params(SceneParams):
    tank_width: float = 0.6  # [m]
    wall_height: float = 0.7  # [m]
    pool_depth: float = 0.1  # [m]
    block_width: float = 0.1  # [m]
    block_height: float = 0.1  # [m]
    drop_height: float = 0.3  # gap between the pool surface and the block's underside [m]
    collision: bool = True
    time_step_guard: str = "adapt"
    t_end: float = 1.0
    speed_max: float = 3.0

    def __post_init__(self):
        super().__post_init__()
        require(self.pool_depth >= 0, "pool_depth", self.pool_depth, "must be >= 0 m")
        require(self.block_width > 2 * self.l0 and self.block_width < self.tank_width, "block_width",
                self.block_width, f"must be in (2 l0, tank_width = {self.tank_width}) m")
        top = self.pool_depth + self.drop_height + self.block_height
        require(self.wall_height > top, "wall_height", self.wall_height, f"must be above the block's top ({top} m)")


def build(p: Params) -> Scene:
    physics = Physics.from_params(p, u_max=(2 * p.g * (p.drop_height + p.block_height)) ** 0.5)
    t = physics.wall_thickness
    W = p.tank_width
    solids = open_tank(W, p.wall_height, t)
    bounds = Box(-t, -t, W + t, p.wall_height)
    x0 = 0.5 * (W - p.block_width)
    y0 = p.pool_depth + p.drop_height
    fluid = [Box(x0, y0, x0 + p.block_width, y0 + p.block_height)]
    if p.pool_depth > 0:
        fluid.append(Box(0.0, 0.0, W, p.pool_depth))
    particles = lattice_particles(p.l0, p.re_over_l0, bounds, fluid, solids)
    return Scene(name="block_drop", params=p,
                 physics=physics,
                 effects=p.effects(), particles=particles, view=bounds,
                 domain=Box(bounds.x0 - 2 * p.l0, bounds.y0 - 2 * p.l0, bounds.x1 + 2 * p.l0, bounds.y1 + 0.5),
                 solids=tuple(solids))
