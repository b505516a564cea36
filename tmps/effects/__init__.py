"""What a scene can name in ``Scene.effects``; see base.py for how an effect plugs into the step.

Each effect is one module here. Gravity and viscosity are the explicit terms of eq. (2), which the
core step carries; the others build their own runtime objects, fields and kernels.
"""
from tmps.effects.base import Effect, EffectRuntime
from tmps.effects.collision import Collision
from tmps.effects.core import FreeSlip, Gravity, Viscosity
from tmps.effects.inflow import Inflow
from tmps.effects.outflow import Outflow
from tmps.effects.periodic import Periodic
from tmps.effects.pressure_smoothing import PressureSmoothing
from tmps.effects.time_step_guard import TimeStepGuard
from tmps.effects.surface_test import CentroidSurfaceTest
from tmps.effects.turbulence import Turbulence
from tmps.effects.wall_pressure import ExtrapolatedWallPressure

__all__ = ["Effect", "EffectRuntime", "CentroidSurfaceTest", "Collision", "ExtrapolatedWallPressure", "FreeSlip",
           "Gravity", "Viscosity", "Inflow", "Outflow", "Periodic", "PressureSmoothing", "TimeStepGuard", "Turbulence"]
