"""Plane Poiseuille flow: a viscous fluid between two walls, driven from rest by a body force along
x, in a channel that is periodic in x. It tests the viscous term, eq. (4), and the no-slip walls
against the series solution of the start-up flow (ChannelProfile).

The defaults (a fluid 77 times as viscous as water in a 1 cm gap) let the flow come within 1% of
its steady parabola in half a second: the viscous time H^2 / nu is 1 s.
"""
from dataclasses import dataclass

from tmps.effects import Periodic
from tmps.errors import require
from tmps.geometry import Box, lattice_particles
from tmps.probes import ChannelProfile
from tmps.scene import Physics, Scene, SceneParams
from tmps.solver import SKIN_OVER_L0


@dataclass(frozen=True)
class Params(SceneParams):
    gap: float = 0.01  # distance H between the wall surfaces [m]
    columns: int = 16  # length of one period in l0
    l0: float = 5.0e-4  # gap / 20
    nu: float = 1.0e-4  # [m^2/s]
    g: float = 0.0  # no gravity across the channel
    g_x: float = 0.08  # driving body force [m/s^2]: steady centreline speed g_x H^2 / (8 nu) = 1 cm/s
    c: float = 0.5  # sound speed [m/s]: Mach 0.02
    dt: float = 1.0e-4
    t_end: float = 0.5
    speed_max: float = 0.01
    fps: float = 20.0

    def __post_init__(self):
        super().__post_init__()
        require(self.gap >= 4 * self.l0, "gap", self.gap, f"must be >= 4 l0 = {4 * self.l0} m")
        layers = self.gap / self.l0
        require(abs(layers - round(layers)) < 1e-6, "l0", self.l0,
                f"the gap ({self.gap} m) must be a whole number of l0: the walls sit on the lattice")
        require(self.g_x != 0, "g_x", self.g_x, "the channel flow needs a driving body force g_x != 0")
        require(self.nu > 0, "nu", self.nu, "the channel flow needs a viscosity nu > 0 m^2/s")
        require(self.viscosity, "viscosity", self.viscosity, "the channel flow needs the viscous term (true)")
        min_columns = 2.5 * (self.re_over_l0 + SKIN_OVER_L0)  # five neighbour cells of (r_e + skin) / 2
        require(self.columns >= min_columns, "columns", self.columns,
                f"a period must be at least {min_columns:.3g} l0 long (five neighbour cells of (r_e + skin) / 2)")


def build(p: Params) -> Scene:
    physics = Physics.from_params(p, u_max=p.g_x * p.gap**2 / (8 * p.nu))
    t = physics.wall_thickness
    length = p.columns * p.l0
    solids = [Box(0.0, -t, length, 0.0), Box(0.0, p.gap, length, p.gap + t)]
    # the lattice spans exactly the period (a node column past it would read as open space)
    bounds = Box(0.0, -t, (p.columns - 0.5) * p.l0, p.gap + t)
    particles = lattice_particles(p.l0, p.re_over_l0, bounds, [Box(0.0, 0.0, length, p.gap)], solids)
    return Scene(
        name="poiseuille",
        params=p,
        physics=physics,
        effects=p.effects(Periodic()),
        particles=particles,
        domain=Box(0.0, -t - 2 * p.l0, length, p.gap + t + 2 * p.l0),
        view=Box(0.0, -t, length, p.gap + t),
        solids=tuple(solids),
        probes=(ChannelProfile(gap=p.gap, g_x=p.g_x, nu=p.nu, l0=p.l0),),
    )
