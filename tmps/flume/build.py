"""The drop-structure flume of the source paper (§3.1): inflow, a 10 cm step, a weir and an outlet.

Coordinates: x from the step face downstream, y from the downstream bed up (metres). The upstream
channel's bed is h_step above the downstream bed; water enters at x = -upstream_length through an
inflow zone; a weir plate of crest height h_weir stands at x = weir_x; fluid past its downstream face
leaves through the outlet. A scene either fixes h_weir or asks for a tailwater depth h_out at
station_x, which ``FlumeMonitor`` reaches by moving the crest during spin-up.
"""
from dataclasses import dataclass
import functools
import math
import typing

import numpy as np

from tmps.effects import Inflow, Outflow
from tmps.effects.bodies import RigidBodies
from tmps.errors import require
from tmps.flume.approach import ApproachProfile
from tmps.flume.apron import ApronLog
from tmps.flume.gauges import Gauges
from tmps.flume.monitor import FlumeMonitor
from tmps.flume.tailwater import crest_for, fixed_bed_crest
from tmps.geometry import Box, ParticleSet, lattice_particles
from tmps.kinds import Kind
from tmps.probes.bodies import ReleaseAt, release_bodies
from tmps.scene import Physics, Scene, SceneParams


FLUME_GAUGES_X = (0.10, 0.30, 0.60)  # water-level gauges every flume has, with one at the station [m]
TAILWATER_SET_BY = ("controller", "fixed_bed_crest")
FIXED_BED_FIRST_HOLD = 8.0  # with the fixed-bed crest, the hold's first interval ends then [s]


@dataclass(frozen=True)
class FlumeParams(SceneParams):
    """Parameters of the drop flume; defaults are the paper's §3.1 case."""

    h_step: float = 0.10  # drop height [m]
    h_in: float = 0.05  # inflow depth [m]
    v_in: float = 0.8  # inflow velocity [m/s] (q_in = 400 cm^2/s)
    upstream_length: float = 0.30  # inlet section to step face [m]
    inflow_profile: str = "uniform"  # the inlet's velocity profile: uniform, power or log (tmps.effects.inflow)
    profile_exponent: float = 1.0 / 7.0  # the power law's exponent [-]
    bed_roughness: float = 0.001  # the log law's Nikuradse roughness of the approach channel's bed [m]
    weir_x: float = 1.40  # upstream face of the weir plate, from the step face [m]
    weir_thickness: typing.Optional[float] = None  # plate thickness [m], at least 3 l0; None: 4 l0
    h_weir: typing.Optional[float] = None  # fixed crest height [m]; with h_out, the controller's start
    h_out: typing.Optional[float] = None  # target tailwater depth at station_x [m]; None: fixed weir
    tailwater_set_by: str = "controller"  # how the crest is found for h_out: controller (searched from the weir
    # equation) or fixed_bed_crest (the crest measured for h_out over the fixed bed, tmps/data/fixed_bed_crests.csv;
    # then only the hold corrects it)
    h_out_levels: typing.Tuple[float, ...] = ()  # further targets, each held and observed in turn after h_out [m]
    station_x: float = 1.00  # where the tailwater depth is measured [m]
    station_reach: float = 0.10  # the station depth: the mean surface over this reach centred on station_x [m]
    h_init: typing.Optional[float] = None  # initial still-water depth below the step [m]; None: h_out, or over a
    # fixed weir crest + 1.5 y_c
    gauges_x: typing.Tuple[float, ...] = ()  # water-level gauges besides those at 10, 30, 60 cm and the station [m]
    probe_points: typing.Tuple[float, ...] = ()  # point probes of u, v, P: x1,y1,x2,y2,... [m]
    wall_height: float = 0.30  # flume side-wall height above the downstream bed [m]
    back_wall_top: typing.Optional[float] = None  # top of the wall behind the inflow zone, above the downstream bed [m]; None: h_step + 2 h_in
    controller: str = "pi"  # "pi": weir-equation start, then PI; "integral": crest += control_gain * error
    control_start: typing.Optional[float] = None  # controller starts [s]; None: 4 s with "pi", 2 s with "integral",
    # 8 s with the fixed-bed crest (its hold's first move, once the start-up's surge has passed)
    control_interval: float = 2.0  # controller period [s]
    control_gain: float = 0.6  # "integral": crest change per metre of depth error
    control_kp: float = 0.5  # "pi": crest change per metre of change of the depth error
    control_ki: float = 0.6  # "pi": crest change per metre of depth error, each interval
    control_tolerance: float = 0.001  # |depth error| [m] that counts as settled
    control_max_time: float = 30.0  # crest freezes at the latest then [s]
    hold_gain: float = 0.5  # after the freeze: crest change per metre of depth error, each hold_interval (0: fixed)
    hold_interval: float = 2.0  # the hold's period [s]
    steady_window: float = 1.0  # outflow is averaged over this window [s]
    steady_tolerance: float = 0.02  # steady: |q_out / q_in - 1| below this
    average_time: float = 4.0  # observation after the steady state: averaged, and in regime.WINDOW pieces [s]
    t_end: float = 60.0  # hard cap [s]; the run ends earlier once averaged
    speed_max: float = 2.0
    frame_width: int = 1280
    fps: float = 20.0

    def __post_init__(self):
        super().__post_init__()
        require(self.h_in > 0, "h_in", self.h_in, "inflow depth must be > 0 m")
        require(self.v_in > 0, "v_in", self.v_in, "inflow velocity must be > 0 m/s")
        require(self.h_in >= 2 * self.l0, "h_in", self.h_in, f"inflow depth must be >= 2 l0 = {2 * self.l0} m")
        flume_inflow(self)  # the profile's parameters, checked
        require(self.h_step >= 0, "h_step", self.h_step, "step height must be >= 0 m")
        require(self.upstream_length >= 4 * self.re_over_l0 * self.l0, "upstream_length", self.upstream_length,
                f"must be >= 4 r_e = {4 * self.re_over_l0 * self.l0:.4g} m")
        require(self.weir_thickness is None or self.weir_thickness >= 3 * self.l0, "weir_thickness",
                self.weir_thickness, f"must be >= 3 l0 = {3 * self.l0} m")
        require(self.wall_height > self.h_step + self.h_in, "wall_height", self.wall_height,
                f"side walls must be higher than the inflow surface (h_step + h_in = {self.h_step + self.h_in} m)")
        if self.back_wall_top is not None:
            require(self.h_step + self.h_in < self.back_wall_top <= self.wall_height, "back_wall_top", self.back_wall_top,
                    f"the wall behind the inflow must rise above the inflow surface and no higher than the side walls: "
                    f"({self.h_step + self.h_in:.4g}, {self.wall_height:.4g}] m")
        require(0 < self.station_x < self.weir_x, "station_x", self.station_x,
                f"the station must lie between the step (0) and the weir (weir_x = {self.weir_x} m)")
        require(0.01 <= self.station_reach and 0 < self.station_x - 0.5 * self.station_reach
                and self.station_x + 0.5 * self.station_reach < self.weir_x, "station_reach", self.station_reach,
                f"the station's reach must be at least one profile bin (0.01 m) and lie between the step and the weir: "
                f"[0.01, {2 * min(self.station_x, self.weir_x - self.station_x):.4g}) m")
        require(self.h_weir is not None or self.h_out is not None, "h_weir", self.h_weir,
                "give a weir crest height h_weir or a target tailwater depth h_out")
        require(self.tailwater_set_by in TAILWATER_SET_BY, "tailwater_set_by", self.tailwater_set_by,
                f"one of {', '.join(TAILWATER_SET_BY)}")
        if self.fixed_bed_crest:
            require(self.h_weir is None, "h_weir", self.h_weir,
                    "with h_out and the fixed-bed crest the crest comes from h_out: give one of them")
            for target in (self.h_out,) + tuple(self.h_out_levels):
                fixed_bed_crest(target, self)  # refused outside the measured tailwaters and flume
        if self.h_weir is not None:
            require(self.l0 <= self.h_weir < self.wall_height, "h_weir", self.h_weir,
                    f"the weir crest must be in [l0, wall_height) = [{self.l0}, {self.wall_height}) m")
        if self.h_out is not None:
            require(self.h_out < self.wall_height, "h_out", self.h_out,
                    f"the target depth must be below the side walls (wall_height = {self.wall_height} m)")
            crest = self.h_weir if self.h_weir is not None else self.crest_guess()
            require(self.h_out > crest, "h_out", self.h_out,
                    f"the target depth must be above the weir crest ({crest:.4g} m)")
        for x in self.gauges_x:
            require(-self.upstream_length < x < self.weir_x, "gauges_x", x,
                    f"a gauge must stand in the flume, between the inlet (-{self.upstream_length} m) and the weir "
                    f"(weir_x = {self.weir_x} m)")
        require(len(self.probe_points) % 2 == 0, "probe_points", self.probe_points,
                "give x,y pairs: x1,y1,x2,y2,...")
        require(not self.h_out_levels or self.h_out is not None, "h_out_levels", self.h_out_levels,
                "further tailwater targets need a first one, h_out")
        for level in self.h_out_levels:
            require(self.crest_for_target(level) < level < self.wall_height, "h_out_levels", level,
                    f"each target depth must be above its weir crest ({self.crest_for_target(level):.4g} m) and below "
                    f"the side walls (wall_height = {self.wall_height} m)")
        if self.h_init is not None:
            require(0 <= self.h_init < self.wall_height, "h_init", self.h_init,
                    f"must be in [0, wall_height = {self.wall_height}) m")
        require(self.control_interval > 0 and self.control_gain > 0, "control_gain", self.control_gain,
                "controller gain and interval must be > 0")
        require(self.controller in ("pi", "integral"), "controller", self.controller, "choose pi or integral")
        require(self.control_start is None or self.control_start >= 0, "control_start", self.control_start,
                "must be >= 0 s (or none: 4 s with pi, 2 s with integral)")
        require(0 <= self.hold_gain <= 1.5, "hold_gain", self.hold_gain,
                "the hold's gain must be in [0, 1.5] (0: the crest stays where it froze)")
        require(self.hold_interval > 0, "hold_interval", self.hold_interval, "the hold's period must be > 0 s")
        require(0 <= self.control_kp <= 2 and 0 < self.control_ki <= 2, "control_ki", (self.control_kp, self.control_ki),
                "PI gains must be in [0, 2] (kp) and (0, 2] (ki)")
        require(self.average_time > 0 and self.steady_window > 0, "average_time", self.average_time,
                "averaging and steady windows must be > 0 s")

    @property
    def first_control(self) -> float:
        """When the controller first acts: "pi" lets the start-up transient of the pool pass first. With
        the fixed-bed crest the crest is right from the start and the hold waits longer: at l0 = 5 mm,
        with the pool started at the target, the surge of the start-up stood 5.6 mm above it over
        2-4 s, and a hold that answered it at 4 s swung the pool for 12 s (docs/flume.md)."""
        if self.control_start is not None:
            return self.control_start
        if self.fixed_bed_crest:
            return FIXED_BED_FIRST_HOLD
        return 4.0 if self.controller == "pi" else 2.0

    @property
    def plate_thickness(self) -> float:
        return self.weir_thickness if self.weir_thickness is not None else 4 * self.l0

    @property
    def back_wall_y(self) -> float:
        """The top of the wall behind the inflow zone, above the downstream bed [m]."""
        return self.back_wall_top if self.back_wall_top is not None else self.h_step + 2 * self.h_in

    @property
    def q_in(self) -> float:
        return self.h_in * self.v_in

    def critical_depth(self) -> float:
        return (self.q_in**2 / self.g) ** (1.0 / 3.0)

    @property
    def fixed_bed_crest(self) -> bool:
        """True if the crest is the one measured for h_out over the fixed bed (not searched, nor given)."""
        return self.tailwater_set_by == "fixed_bed_crest" and self.h_out is not None

    def crest_for_target(self, target: float) -> float:
        """The crest a target tailwater starts from: the fixed-bed crest, or the weir equation's."""
        return fixed_bed_crest(target) if self.fixed_bed_crest else crest_for(self, target)

    def crest_guess(self) -> float:
        """The starting crest for h_out (``crest_for_target``), or the fixed crest."""
        return self.h_weir if self.h_out is None else self.crest_for_target(self.h_out)


def weir_plate(p: FlumeParams, wall_thickness: float, crest: float) -> ParticleSet:
    """The weir plate's particles, rows aligned to the crest (so the crest is not tied to the
    lattice). The plate fills its slot in the bed down to the bed's dummy layers, so plate and bed
    meet without a gap: WALL on its top and on its two faces down to the bed's wall layer, DUMMY
    elsewhere."""
    l0 = p.l0
    cols = int(round(p.plate_thickness / l0))
    bottom = -wall_thickness
    rows = int(math.floor((crest - bottom) / l0 - 0.5 + 1e-9)) + 1
    xs = p.weir_x + (np.arange(cols) + 0.5) * l0
    ys = crest - (np.arange(rows) + 0.5) * l0
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    col, row = np.meshgrid(np.arange(cols), np.arange(rows), indexing="ij")
    face = ((col == 0) | (col == cols - 1)) & (gy > -l0)
    kinds = np.where(face | (row == 0), Kind.WALL, Kind.DUMMY).astype(np.int32)
    positions = np.stack([gx.ravel(), gy.ravel()], axis=1)
    return ParticleSet(positions, np.zeros_like(positions), kinds.ravel())


@dataclass(frozen=True)
class FlumeGeometry:
    bed_x0: float  # upstream end of the flume
    x_outlet: float  # fluid beyond is removed
    solids: tuple

    @staticmethod
    def bed_at(p: FlumeParams, x):
        return np.where(np.asarray(x) < 0.0, p.h_step, 0.0)


def flume_inflow(p: FlumeParams) -> Inflow:
    """The flume's inlet: h_in deep at v_in on the upstream bed, its rows at the scene's profile."""
    return Inflow(x_end=-p.upstream_length, bed=p.h_step, depth=p.h_in, velocity=p.v_in, l0=p.l0,
                  profile=p.inflow_profile, exponent=p.profile_exponent, roughness=p.bed_roughness)


def build_flume(p: FlumeParams, name: str, bodies=(), release_at=None, derived=None) -> Scene:
    """The flume of ``p``; with ``bodies`` (tmps.shapes.Body), those bodies in it, held
    until the observation begins (the tailwater set and the flow steady), or until ``release_at``
    [s] if given, then free. ``derived``: what the scene derived from its own parameters, for the
    summary."""
    l0 = p.l0
    inflow = flume_inflow(p)
    u_top = float(inflow.row_velocities.max())
    physics = Physics.from_params(p, u_max=math.sqrt(u_top**2 + 2 * p.g * (p.h_step + p.h_in)), q_in=inflow.discharge)
    t = physics.wall_thickness
    x_outlet = p.weir_x + p.plate_thickness
    x0 = inflow.x_start - t
    solids = (
        Box(x0, -t, 0.0, p.h_step),  # upstream bed and the step face at x = 0
        Box(x0, -t, inflow.x_start, p.back_wall_y),  # back wall behind the inflow zone
        Box(0.0 - l0, -t, x_outlet, 0.0),  # downstream bed
    )
    bounds = Box(x0, -t, x_outlet, p.wall_height)
    slot = Box(p.weir_x, -t, x_outlet, 0.0)  # the bed under the weir plate belongs to the plate
    crest = p.h_weir if p.h_weir is not None else p.crest_guess()
    h_init = p.h_init if p.h_init is not None else (p.h_out if p.h_out is not None else crest + 1.5 * p.critical_depth())
    fluid_boxes = [Box(inflow.x_start, p.h_step, 0.0, p.h_step + inflow.rows * l0)]
    if h_init >= l0:
        fluid_boxes.append(Box(0.0, 0.0, p.weir_x, h_init))
    base = lattice_particles(l0, p.re_over_l0, bounds, fluid_boxes, list(solids), hollows=[slot])
    kinds = base.kinds.copy()
    velocities = base.velocities.copy()
    upstream = (base.kinds == Kind.FLUID) & (base.positions[:, 0] < 0.0)
    row = np.clip(np.floor((base.positions[:, 1] - p.h_step) / l0).astype(int), 0, inflow.rows - 1)
    velocities[upstream, 0] = inflow.row_velocities[row[upstream]]  # the approach channel starts with the inlet's profile
    velocities[upstream, 1] = 0.0
    kinds[upstream & (base.positions[:, 0] < inflow.x_end)] = Kind.INFLOW
    plate = weir_plate(p, t, crest)
    keep = ~((kinds == Kind.FLUID) & (base.positions[:, 0] > p.weir_x - 0.5 * l0))  # no water in the plate
    flume = ParticleSet(base.positions[keep], velocities[keep], kinds[keep])
    body_effects, removed, body_log, release = (), 0, None, ()
    if bodies:
        weir_wall = Box(p.weir_x, -t, x_outlet, p.wall_height)  # what the bodies touch of the weir (the crest moves)
        flume, record, removed = RigidBodies.from_params(p, bodies, solids + (weir_wall,), hold=True).place(flume)
        body_effects, body_log = (record,), ApronLog(approach=True)
    release = (ReleaseAt(release_at),) if bodies and release_at is not None else ()
    particles = ParticleSet(np.concatenate([flume.positions, plate.positions]),
                            np.concatenate([flume.velocities, plate.velocities]),
                            np.concatenate([flume.kinds, plate.kinds]))
    effects = p.effects(inflow, Outflow(x_out=x_outlet), *body_effects)
    pool = (p.weir_x * (max(h_init, p.h_out or 0.0, *p.h_out_levels, crest + 2 * p.critical_depth()) + 0.05)) / l0**2
    capacity = int(len(particles) + pool + 20 * inflow.rows) + 1000
    geometry = FlumeGeometry(bed_x0=x0, x_outlet=x_outlet, solids=solids)
    weir_box = Box(p.weir_x, -t, x_outlet, crest)
    monitor = FlumeMonitor(p, physics, inflow, geometry, crest, plate_ids=range(len(flume.kinds), len(particles)),
                           plate_builder=functools.partial(weir_plate, p, t), weir_box=weir_box,
                           on_observation=(release_bodies,) if bodies and release_at is None else (),
                           body_log=body_log)
    gauges = Gauges(sorted(set(FLUME_GAUGES_X + (p.station_x,) + tuple(p.gauges_x))),
                    list(zip(p.probe_points[0::2], p.probe_points[1::2])), physics,
                    bed_at=functools.partial(FlumeGeometry.bed_at, p))
    return Scene(name=name, params=p, physics=physics, effects=effects, particles=particles,
                 domain=Box(x0 - 2 * l0, -t - 2 * l0, x_outlet + 2 * l0, p.wall_height + 0.1),
                 view=Box(x0, -t, x_outlet, p.wall_height),
                 probes=(monitor, gauges, ApproachProfile(inflow)) + ((body_log,) if bodies else ()) + release,
                 capacity=capacity, solids=solids + (weir_box,), fluid_removed_at_start=removed, derived=derived or {})

