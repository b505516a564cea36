"""Still water in a closed tank: the pressure should settle to rho g (H - z).

Needs gravity only; no viscosity (the water is at rest), no inflow.
"""
from dataclasses import dataclass

import numpy as np

from tmps.errors import require
from tmps.geometry import Box, ParticleSet, lattice_particles, open_tank
from tmps.kinds import Kind
from tmps.flume.gauges import Gauges, flat_bed
from tmps.probes import PressureProfile
from tmps.scene import Physics, Scene, SceneParams


@dataclass(frozen=True)
class Params(SceneParams):
    depth: float = 0.2  # water depth H [m]
    width: float = 0.2  # tank width [m]
    wall_height: float = 0.3  # tank wall height above its floor [m]
    viscosity: bool = False  # still water needs no viscosity
    close_pairs: int = 0  # a hard case: interior particles that start 0.4 l0 from a neighbour
    t_end: float = 1.0
    speed_max: float = 0.05

    def __post_init__(self):
        super().__post_init__()
        require(self.depth >= 2 * self.l0, "depth", self.depth, f"water depth must be >= 2 l0 = {2 * self.l0} m")
        require(self.width >= 2 * self.l0, "width", self.width, f"tank width must be >= 2 l0 = {2 * self.l0} m")
        require(self.close_pairs >= 0, "close_pairs", self.close_pairs, "must be >= 0")
        require(self.wall_height >= self.depth, "wall_height", self.wall_height,
                f"the tank walls must be at least as high as the water (depth = {self.depth} m)")


def build(p: Params) -> Scene:
    physics = Physics.from_params(p, u_max=(2 * p.g * p.depth) ** 0.5)
    t = physics.wall_thickness
    solids = open_tank(p.width, p.wall_height, t)
    bounds = Box(-t, -t, p.width + t, p.wall_height)
    particles = lattice_particles(p.l0, p.re_over_l0, bounds, [Box(0.0, 0.0, p.width, p.depth)], solids)
    if p.close_pairs:
        particles = with_close_pairs(particles, p)
    domain = Box(bounds.x0 - 2 * p.l0, bounds.y0 - 2 * p.l0, bounds.x1 + 2 * p.l0, bounds.y1 + 0.3)  # room for spray
    return Scene(
        name="hydrostatic",
        params=p,
        physics=physics,
        effects=p.effects(),
        particles=particles,
        domain=domain,
        view=bounds,
        solids=tuple(solids),
        probes=(PressureProfile(depth=p.depth, width=p.width, physics=physics,
                                average_from=0.5 * p.t_end),
                Gauges([0.5 * p.width], [(0.5 * p.width, 0.5 * p.depth)], physics, bed_at=flat_bed)),
    )


def with_close_pairs(particles: ParticleSet, p: Params) -> ParticleSet:
    """Move ``close_pairs`` water particles, spread over the interior at least 5 l0 from any wall and
    the surface, to 0.4 l0 from their right-hand neighbour."""
    x = particles.positions.copy()
    water = np.flatnonzero(particles.kinds == Kind.FLUID)
    margin = 5 * p.l0
    inner = water[(x[water, 0] > margin) & (x[water, 0] < p.width - margin) & (x[water, 1] > margin)
                  & (x[water, 1] < p.depth - margin)]
    require(len(inner) >= 2 * p.close_pairs, "close_pairs", p.close_pairs,
            f"the tank's interior holds room for {len(inner) // 2} pairs")
    for k in inner[:: max(1, len(inner) // p.close_pairs)][: p.close_pairs]:
        x[k, 0] += 0.6 * p.l0
    return ParticleSet(x, particles.velocities, particles.kinds)
