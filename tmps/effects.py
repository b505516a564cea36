"""Physical effects a scene can ask for. The solver compiles in and allocates only the named ones.

Effects with parameters carry them in a small frozen record on the Scene (``Inflow``, ``Outflow``).
"""
from dataclasses import dataclass
from enum import Enum

from tmps.errors import require


class Effect(str, Enum):
    GRAVITY = "gravity"  # body force g in eq. (2)
    VISCOSITY = "viscosity"  # nu * Laplacian (4) in eq. (2)
    INFLOW = "inflow"  # particles with a prescribed velocity enter through an inlet
    OUTFLOW = "outflow"  # fluid past an outlet line is removed and its slot reused
    COLLISION = "collision"  # approaching particles closer than a distance exchange momentum
    TIME_STEP_GUARD = "time_step_guard"  # Courant, viscous and body-force limits checked every step
    PERIODIC = "periodic"  # the domain's x-extent is one period: what leaves one end enters the other

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class Inflow:
    """An inlet of INFLOW particles moving at ``velocity`` along +x, ``depth`` deep on a bed at ``bed``.

    The inflow zone [x_start, x_end] is ``columns`` lattice columns long. Its particles move with the
    prescribed velocity and take part in number density, pressure and viscosity like a moving wall;
    one that passes x_end becomes FLUID. A new column enters at x_start each time the inflow has
    moved one l0, so that the volume delivered is exactly depth * velocity * t (to one column).
    """

    x_end: float  # the inlet section [m]
    bed: float  # bed elevation under the inlet [m]
    depth: float  # [m]
    velocity: float  # [m/s]
    l0: float
    columns: int = 4

    def __post_init__(self):
        require(self.depth > 0, "h_in", self.depth, "inflow depth must be > 0 m")
        require(self.velocity > 0, "v_in", self.velocity, "inflow velocity must be > 0 m/s")
        require(self.depth >= self.l0, "h_in", self.depth, f"inflow depth must be at least l0 = {self.l0} m")
        require(self.columns >= 3, "inflow columns", self.columns, "must be >= 3 (the zone must be wider than r_e)")

    @property
    def x_start(self) -> float:
        return self.x_end - self.columns * self.l0

    @property
    def rows(self) -> int:
        return int(round(self.depth / self.l0))

    @property
    def discharge(self) -> float:
        """Unit-width discharge delivered [m^2/s]: rows * l0 * velocity."""
        return self.rows * self.l0 * self.velocity


@dataclass(frozen=True)
class Outflow:
    """Fluid particles with x > ``x_out`` are removed; their slots are reused by inflow."""

    x_out: float
