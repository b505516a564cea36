"""Undular jump below a 10 cm drop (paper §3.1, Fig. 1): the flow rides the surface in waves.

Tailwater by default 15.0 cm, reached by moving the weir crest during spin-up from a pool started
at 18 cm. The experiment's undular tailwater, 13.87 cm (--set h_out=0.1387), gives a transitional
flow in tmps at l0 = 5 mm, lowered to from above or raised to from below alike; 15 cm is the
nearest level of the regime map (docs/flume.md) where the undular jump forms, on both of its
branches, and from empty and low pools alike. There the bed flow's reversal is weak and single
windows flip between undular and transitional, so the scene observes ten 1 s windows. The paper's
own simulation ran at 11.02 cm (--set h_out=0.1102), where tmps forms a plunging jet.
"""
from dataclasses import dataclass
import typing

from tmps.flume import FlumeParams, build_flume


@dataclass(frozen=True)
class Params(FlumeParams):
    h_out: typing.Optional[float] = 0.15
    h_init: typing.Optional[float] = 0.18
    average_time: float = 10.0  # ten 1 s windows: the verdict's fraction of undular windows to about +-15%


def build(p: Params):
    return build_flume(p, "undular")
