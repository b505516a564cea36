"""Plunging jet below a 10 cm drop (paper §3.1, Fig. 2): the nappe dives to the bed.

Tailwater by default at the experiment's 10.92 cm (the paper's own simulation ran at 11.37 cm:
--set h_out=0.1137). The weir starts at the crest measured for that tailwater over this fixed bed
(tmps/data/fixed_bed_crests.csv), so that the controller has nothing to search: its hold corrects
the crest while the flow settles and is observed. ``--set tailwater_set_by=controller`` searches
the crest from the weir equation instead (needed for a tailwater or a flume outside the table).
"""
from dataclasses import dataclass
import typing

from tmps.flume import FlumeParams, build_flume


@dataclass(frozen=True)
class Params(FlumeParams):
    h_out: typing.Optional[float] = 0.1092  # the target tailwater at the station [m]
    tailwater_set_by: str = "fixed_bed_crest"  # the crest measured for h_out over the fixed bed, then held


def build(p: Params):
    return build_flume(p, "plunging")
