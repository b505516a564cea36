"""Bed protection below the drop: an apron of concrete blocks on the bed of the paper's flume, and
whether the flow moves them.

The flume of scenes/plunging.py (a 10 cm step, 400 cm^2/s, the tailwater set by the weir) with
square blocks laid edge to edge on the bed from ``apron_start`` to ``apron_end``. The blocks are
rigid bodies (tmps/effects/bodies.py): held in place while the tailwater is set and the flow
settles, then free for the observation (``average_time``), in which the water's pressure and
shear move them against their weight and the bed's friction (``body_friction``). The summary's
``bodies`` section says whether the apron held, which block moved first and when; bodies.csv has
each block's pose and forces, bodies.png their displacements, figure.png their start and end.

Defaults: 3 cm blocks of 2,300 kg/m^3 (concrete) from x = 5 to 50 cm below the step, the tailwater
at the plunging case's 10.92 cm; ``--set h_out=0.15`` for the undular jump.
"""
from dataclasses import dataclass
import math
import typing

from tmps.effects.bodies import Body
from tmps.errors import require
from tmps.flume import FlumeParams, build_flume


@dataclass(frozen=True)
class Params(FlumeParams):
    h_out: typing.Optional[float] = 0.1092
    block_size: float = 0.03  # side of the square blocks [m]
    block_density: float = 2300.0  # [kg/m^3]
    apron_start: float = 0.05  # upstream edge of the first block, from the step face [m]
    apron_end: float = 0.50  # downstream edge of the apron [m]
    release_at: typing.Optional[float] = None  # the blocks are held until then [s]; none: until the observation begins

    def __post_init__(self):
        super().__post_init__()
        require(math.isfinite(self.block_size) and self.block_size >= 2 * self.l0, "block_size", self.block_size,
                f"must be at least 2 l0 = {2 * self.l0:g} m")
        require(abs(self.block_size / self.l0 - round(self.block_size / self.l0)) < 1e-6, "block_size",
                self.block_size, f"must be a whole number of particle spacings (l0 = {self.l0:g} m)")
        require(math.isfinite(self.block_density) and self.block_density > 0, "block_density", self.block_density,
                "must be > 0 kg/m^3")
        require(math.isfinite(self.apron_start) and 0.0 <= self.apron_start, "apron_start", self.apron_start,
                "must be >= 0 m (downstream of the step face)")
        require(math.isfinite(self.apron_end) and self.apron_start + self.block_size <= self.apron_end + 1e-9
                and self.apron_end <= self.station_x, "apron_end", self.apron_end,
                f"must leave room for one block and stay upstream of the station: "
                f"[{self.apron_start + self.block_size:g}, {self.station_x:g}] m")
        require(self.release_at is None or 0.0 <= self.release_at < self.t_end, "release_at", self.release_at,
                f"must be in [0, t_end = {self.t_end:g}) s, or none (the blocks free when the observation begins)")
        require(self.block_size < self.wall_height - self.h_step, "block_size", self.block_size,
                "the blocks must be lower than the flume's walls above the step")

    def blocks(self) -> list:
        count = int(math.floor((self.apron_end - self.apron_start) / self.block_size + 1e-9))
        return [Body("rectangle", self.block_density, self.apron_start + (k + 0.5) * self.block_size,
                     0.5 * self.block_size, width=self.block_size, height=self.block_size) for k in range(count)]


def build(p: Params):
    return build_flume(p, "bed_protection", bodies=p.blocks(), release_at=p.release_at)
