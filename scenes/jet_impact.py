"""A fast horizontal jet striking a vertical wall (a hard case for stability).

Water leaves a nozzle at ``v_jet`` (3 m/s) ``jet_height`` above the floor of a closed tank, flies to
the far wall and hits it; asks for collisions and the time-step guard by default. With ``blocks`` > 0,
that many square concrete blocks (rigid bodies, tmps/effects/bodies.py) lie edge to edge on the floor
against the far wall, where the jet's water falls on them.
"""
from dataclasses import dataclass

from tmps.effects import Inflow
from tmps.effects.bodies import RigidBodies
from tmps.errors import require
from tmps.geometry import Box, ParticleSet, lattice_particles
from tmps.kinds import Kind
from tmps.probes.bodies import BodyLog
from tmps.scene import Physics, Scene, SceneParams
from tmps.shapes import Body


@dataclass(frozen=True)
class Params(SceneParams):
    v_jet: float = 3.0  # [m/s]
    jet_depth: float = 0.02  # nozzle height [m]
    jet_height: float = 0.15  # nozzle floor above the tank floor [m]
    wall_distance: float = 0.3  # nozzle exit to the far wall [m]
    wall_height: float = 0.8  # [m]
    collision: bool = True
    time_step_guard: str = "adapt"
    c: float = 30.0  # Mach 0.1 at the jet speed
    t_end: float = 0.6
    speed_max: float = 4.0
    blocks: int = 0  # concrete blocks on the floor against the far wall
    block_size: float = 0.03  # [m]
    block_density: float = 2300.0  # [kg/m^3]

    def __post_init__(self):
        super().__post_init__()
        require(self.v_jet > 0, "v_jet", self.v_jet, "must be > 0 m/s")
        require(self.jet_depth >= 2 * self.l0, "jet_depth", self.jet_depth, f"must be >= 2 l0 = {2 * self.l0} m")
        require(self.wall_height > self.jet_height + self.jet_depth, "wall_height", self.wall_height,
                "must be above the nozzle")
        require(0 <= self.blocks and self.blocks * self.block_size <= self.wall_distance, "blocks", self.blocks,
                f"must be in [0, wall_distance / block_size = {self.wall_distance / self.block_size:.0f}]")


def build(p: Params) -> Scene:
    l0 = p.l0
    nozzle = 0.1  # nozzle length [m]
    inflow = Inflow(x_end=0.0, bed=p.jet_height, depth=p.jet_depth, velocity=p.v_jet, l0=l0)
    physics = Physics.from_params(p, u_max=p.v_jet, q_in=inflow.discharge)
    t = physics.wall_thickness
    x0, x1 = inflow.x_start - nozzle, p.wall_distance
    solids = [
        Box(x0 - t, -t, x1 + t, 0.0),  # tank floor
        Box(x1, -t, x1 + t, p.wall_height),  # the wall the jet strikes
        Box(x0 - t, -t, x0, p.wall_height),  # back wall
        Box(x0, p.jet_height - t, 0.0, p.jet_height),  # nozzle floor
        Box(x0, p.jet_height - t, inflow.x_start, p.jet_height + 2 * p.jet_depth),  # nozzle back
    ]
    bounds = Box(x0 - t, -t, x1 + t, p.wall_height)
    jet = Box(inflow.x_start, p.jet_height, 0.0, p.jet_height + inflow.rows * l0)
    base = lattice_particles(l0, p.re_over_l0, bounds, [jet], solids, fluid_velocity=(p.v_jet, 0.0))
    kinds = base.kinds.copy()
    kinds[base.kinds == Kind.FLUID] = Kind.INFLOW  # the nozzle's water is the inflow zone
    particles = ParticleSet(base.positions, base.velocities, kinds)
    bodies, probes = (), ()
    if p.blocks:
        blocks = [Body("rectangle", p.block_density, x1 - (k + 0.5) * p.block_size, 0.5 * p.block_size,
                       width=p.block_size, height=p.block_size) for k in range(p.blocks)]
        particles, record, _ = RigidBodies.from_params(p, blocks, solids).place(particles)
        bodies, probes = (record,), (BodyLog(),)
    volume = p.v_jet * p.jet_depth * p.t_end + (x1 - x0) * 0.05
    return Scene(name="jet_impact", params=p, physics=physics,
                 effects=p.effects(inflow, *bodies), particles=particles, view=bounds, probes=probes,
                 domain=Box(bounds.x0 - 2 * l0, bounds.y0 - 2 * l0, bounds.x1 + 2 * l0, bounds.y1 + 0.3),
                 capacity=len(particles) + int(volume / l0**2) + 1000, solids=tuple(solids))
