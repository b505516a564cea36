"""Probes: measurements taken from particle snapshots on a schedule of simulated time.

- ``base``: the ``Probe`` every measurement derives from, and the reference tables of tmps/data;
- ``tank``: the tanks and channels with known answers (hydrostatic pressure, surge front, energy
  budget, Poiseuille start-up);
- ``bodies``: the rigid bodies' log and their release hook.

The drop flume's own probes are in tmps/flume/.
"""
from tmps.probes.base import Probe, load_reference
from tmps.probes.bodies import BodyLog, ReleaseAt, release_bodies
from tmps.probes.tank import BODY_N_RATIO, ChannelProfile, EnergyBudget, PressureProfile, SurgeFront

__all__ = ["BODY_N_RATIO", "BodyLog", "ChannelProfile", "EnergyBudget", "PressureProfile", "Probe", "ReleaseAt",
           "SurgeFront", "load_reference", "release_bodies"]
