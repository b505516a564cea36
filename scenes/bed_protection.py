"""Bed protection below the drop: an apron of concrete blocks on the bed of the paper's flume, and
whether the flow moves them.

The flume of scenes/plunging.py (a 10 cm step, 400 cm^2/s, the tailwater set by the weir) with
square blocks laid edge to edge on the bed from ``apron_start`` to ``apron_end``. The blocks are
rigid bodies (tmps/effects/bodies.py): held in place while the flow settles, then free, and the
water's pressure and shear move them against their weight and the bed's friction
(``body_friction``). The summary's ``bodies`` section says whether the apron held, which block
moved first and when; bodies.csv has each block's pose and forces, bodies.png their
displacements, figure.png their start and end.

Defaults: 3 cm blocks of 2,300 kg/m^3 (concrete) from x = 5 to 50 cm below the step, the tailwater
at the plunging case's 10.92 cm; ``--set h_out=0.15`` for the undular jump.

The tailwater: by default (``tailwater_set_by=fixed_bed_crest``) ``h_out`` is the target and the
weir's crest is fixed from the start at the crest that gives h_out over the fixed bed
(tmps/data/fixed_bed_crests.csv, measured for 10.92-18 cm at l0 = 5 mm in the paper's flume,
interpolated between; another step, inflow, weir or station is refused; at another spacing the
crest differs: at 2.5 mm 10.92 cm needs 4.00 cm, not 3.78). The crest taken is in summary.json's
``derived`` section (``crest_m``). The blocks are held until ``release_at`` (10 s: the flow has long
settled) and observed until ``t_end`` (13 s); a run that ends before ``release_at`` keeps them held,
and the verdict says so. ``release_at=none`` frees them when the flume's observation begins (the
tailwater set and the flow steady). With ``tailwater_set_by=controller`` the controller searches
the crest with the apron in place (give it ``release_at=none`` and ``t_end=60``); with the apron on
the bed the station depth swings by about 1 cm, so the controller may not settle; the blocks then
stay held, and the verdict says so. ``h_out=none`` with ``h_weir`` fixes the weir at a crest of
one's own.
"""
from dataclasses import dataclass, replace
import math
import typing

from tmps.errors import require
from tmps.flume import FlumeParams, build_flume
from tmps.flume.tailwater import FIXED_BED_CRESTS, fixed_bed_flume
from tmps.shapes import Body


@dataclass(frozen=True)
class Params(FlumeParams):
    h_out: typing.Optional[float] = 0.1092  # the target tailwater at the station [m] (the plunging jet's)
    tailwater_set_by: str = "fixed_bed_crest"  # the crest measured for h_out over the fixed bed
    hold_gain: float = 0.0  # the crest stays where the fixed bed put it (the apron map's blocks saw that crest)
    block_size: float = 0.03  # side of the square blocks [m]
    block_density: float = 2300.0  # [kg/m^3]
    apron_start: float = 0.05  # upstream edge of the first block, from the step face [m]
    apron_end: float = 0.50  # downstream edge of the apron [m]
    release_at: typing.Optional[float] = 10.0  # the blocks are held until then [s]; none: until the observation begins
    average_time: float = 60.0  # the flume's observation: from the steady flow to the run's end
    t_end: float = 13.0  # [s]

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
        require(self.release_at is None or 0.0 <= self.release_at, "release_at", self.release_at,
                "must be >= 0 s (the blocks stay held if the run ends before it), or none (freed when the "
                "observation begins)")
        require(self.block_size < self.wall_height - self.h_step, "block_size", self.block_size,
                "the blocks must be lower than the flume's walls above the step")

    def blocks(self) -> list:
        count = int(math.floor((self.apron_end - self.apron_start) / self.block_size + 1e-9))
        return [Body("rectangle", self.block_density, self.apron_start + (k + 0.5) * self.block_size,
                     0.5 * self.block_size, width=self.block_size, height=self.block_size) for k in range(count)]


def build(p: Params):
    derived = {"tailwater_set_by": p.tailwater_set_by if p.h_out is not None else "h_weir"}
    if p.fixed_bed_crest:
        derived.update(h_out_target_m=p.h_out, crest_m=p.crest_guess(), crest_from=f"tmps/data/{FIXED_BED_CRESTS}",
                       crest_measured_at_l0_m=fixed_bed_flume("numerics")["l0"])
        if p.h_init is None:  # the pool starts as over a fixed weir, as the apron map's runs did
            p = replace(p, h_init=p.crest_guess() + 1.5 * p.critical_depth())
    return build_flume(p, "bed_protection", bodies=p.blocks(), release_at=p.release_at, derived=derived)
