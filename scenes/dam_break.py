"""Dam break over a dry bed (Koshizuka & Oka 1996): a column L wide and 2L high collapses in a tank 4L long.

The surge front is compared with the experiment (tmps/data/dam_break_front_koshizuka_oka_1996.csv).
"""
from dataclasses import dataclass

from tmps.errors import require
from tmps.geometry import Box, lattice_particles, open_tank
from tmps.probes import SurgeFront
from tmps.scene import Physics, Scene, SceneParams


@dataclass(frozen=True)
class Params(SceneParams):
    column_width: float = 0.146  # L [m]
    column_height: float = 0.292  # 2L [m]
    tank_length: float = 0.584  # 4L [m]
    wall_height: float = 0.438  # 3L [m]
    lid: bool = False  # close the tank at wall_height
    t_end: float = 1.0
    speed_max: float = 3.0

    def __post_init__(self):
        super().__post_init__()
        require(self.column_width >= 2 * self.l0, "column_width", self.column_width, f"must be >= 2 l0 = {2 * self.l0} m")
        require(self.column_height >= 2 * self.l0, "column_height", self.column_height, f"must be >= 2 l0 = {2 * self.l0} m")
        require(self.column_width < self.tank_length <= 100.0, "tank_length", self.tank_length,
                f"the tank must be longer than the column (column_width = {self.column_width} m) and at most 100 m")
        require(self.wall_height >= self.column_height, "wall_height", self.wall_height,
                f"the tank walls must be at least as high as the column ({self.column_height} m)")


def build(p: Params) -> Scene:
    physics = Physics.from_params(p, u_max=(2 * p.g * p.column_height) ** 0.5)
    t = physics.wall_thickness
    L = p.tank_length
    solids = open_tank(L, p.wall_height, t)
    if p.lid:
        solids[1:] = [Box(-t, -t, 0.0, p.wall_height + t), Box(L, -t, L + t, p.wall_height + t)]
        solids.append(Box(-t, p.wall_height, L + t, p.wall_height + t))
    bounds = Box(-t, -t, L + t, p.wall_height + (t if p.lid else 0.0))
    column = Box(0.0, 0.0, p.column_width, p.column_height)
    particles = lattice_particles(p.l0, p.re_over_l0, bounds, [column], solids)
    return Scene(
        name="dam_break",
        params=p,
        physics=physics,
        effects=p.effects(),
        particles=particles,
        domain=Box(bounds.x0 - 2 * p.l0, bounds.y0 - 2 * p.l0, bounds.x1 + 2 * p.l0, bounds.y1 + 2 * p.column_height),  # room for spray
        view=bounds,
        solids=tuple(solids),
        probes=(SurgeFront(column_width=p.column_width, g=p.g, l0=p.l0,
                           n0=physics.n0),),
    )
