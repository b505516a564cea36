"""Periodic x: the domain's x-extent is one period; what leaves one end enters the other.

The neighbour grid carries it (tmps/neighbours.py): cells tile the period, positions wrap when the
lists are built, the search window wraps round the seam and pair vectors take the nearest image.
"""
from dataclasses import dataclass

from tmps.effects.base import Effect


@dataclass(frozen=True)
class Periodic(Effect):
    name = "periodic"

    def grid_options(self) -> dict:
        return {"periodic_x": True}
