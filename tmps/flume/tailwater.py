"""The tailwater control: ``TailwaterController`` moves the weir crest until the depth at the
station holds a target, and ``WeirPlate`` rebuilds the plate at the new crest.

With ``controller = "pi"`` the crest starts where the weir equation puts it (``crest_for``), and
every ``control_interval`` it moves by a PI step on the depth error e (averaged over the second
half of the interval, after the pool has answered the last move): kp (e - e_last) + ki e, clamped
to the flume (the step form has no integral to wind up); within ``control_tolerance`` it does not
move (a dead band: the surface's waves make the interval means scatter by about a millimetre).
With ``controller = "integral"`` it starts from the broad-crested estimate (head 1.5 y_c) and moves
by ``control_gain`` e. It freezes once the error has stayed within ``control_tolerance`` for two
intervals, or has alternated in sign for three within HUNTING_BAND tolerances (the crest is right
to within the waves' scatter), or ``control_max_time`` after the target was set. A new target (``retarget``, as a regime map steps its levels) starts it again from
the weir equation's crest for that target.

After the freeze the crest is held, not fixed (``hold``): every ``hold_interval`` the mean
station depth over the whole interval is compared with the target, and where it has left the
target by more than half the tolerance the crest moves by ``hold_gain`` times the error, an
integral correction (the pool answers a move of the crest within about a second: a millimetre of
it over the 1.4 m pool is filled by the change of the weir's outflow, 1.5 q / H per metre of head,
in L H / (1.5 q) = 0.8 s). The hold's interval is longer than that response (2 s) and its gain
below one (0.5), so that it does not chase its own last move: at l0 = 10 mm a gain of 1 every
1 s rocked the pool with a period of about 5 s and 1.7 mm. The observation begins only once two
intervals after the freeze have held the target within the tolerance. The pool keeps adjusting after the freeze (at
l0 = 10 mm it sank 2-3 mm below the target within 2 s), so without it a level is observed at a
depth other than the one asked for. ``hold_gain = 0`` fixes the crest at the freeze.

With ``tailwater_set_by = "fixed_bed_crest"`` (the main job's) the crest is known before the run:
the one measured for the target over the fixed bed of the paper's flume (``fixed_bed_crest``, from
tmps/data/fixed_bed_crests.csv). The controller then starts frozen and only holds: the hold's first
interval ends ``first_control`` after the start and averages the ``hold_interval`` before it, so
that the start-up's first seconds move nothing.
"""
from dataclasses import replace
import functools
from importlib.resources import files
import math

import numpy as np

from tmps.errors import require

# Rehbock's form of the sharp-crested weir, q = Cd (2/3) sqrt(2 g) H^1.5 with Cd = A + B H / P (P the
# crest height), its constant A measured in tmps's own flume (l0 = 5 mm): crests 3.66, 4.08, 6.51
# and 6.12 cm held 10.84, 11.26, 14.00 and 13.68 cm at the station (Cd - 0.08 H / P = 0.54-0.57).
WEIR_CD_A, WEIR_CD_B = 0.555, 0.08
HUNTING_BAND = 2.0  # errors alternating in sign within this many tolerances for three intervals: settled


def weir_head(q: float, depth: float, g: float) -> float:
    """The head H over the crest that passes q with the water ``depth`` deep upstream of the weir."""
    head = 0.6 * depth
    for _ in range(50):  # fixed point: Cd depends on H / P
        crest = max(depth - head, 1e-6)
        head = (q / ((WEIR_CD_A + WEIR_CD_B * head / crest) * (2.0 / 3.0) * math.sqrt(2.0 * g))) ** (2.0 / 3.0)
    return head


def crest_for(p, target: float) -> float:
    """The starting crest for a target tailwater depth, at least l0: with the "pi" controller from
    the weir equation, with "integral" from the broad-crested weir (head 1.5 y_c over the crest)."""
    head = weir_head(p.q_in, target, p.g) if p.controller == "pi" else 1.5 * p.critical_depth()
    return max(p.l0, target - head)


FIXED_BED_CRESTS = "fixed_bed_crests.csv"  # in tmps/data: the crest of each tailwater over the fixed bed at l0 = 5 mm


@functools.lru_cache(maxsize=1)
def _fixed_bed_text() -> str:
    """The packaged table, read once per process (a scene's checks, its crest and its summary use it)."""
    return files("tmps").joinpath("data", FIXED_BED_CRESTS).read_text(encoding="utf-8")


def fixed_bed_crests() -> np.ndarray:
    """The fixed-bed flume's measured tailwaters, a structured array with fields target_m, crest_m,
    depth_m and verdict (tmps/data/fixed_bed_crests.csv, with its source in its header)."""
    lines = [line for line in _fixed_bed_text().splitlines() if line and not line.startswith("#")]
    return np.genfromtxt(lines, delimiter=",", names=True, dtype=None, encoding="utf-8")


def fixed_bed_flume(line_name: str = "flume") -> dict:
    """The flume the fixed-bed crests were measured in (or with ``"numerics"`` the spacing and time
    step): parameter -> value (a float, or a string), from the table's ``# flume:`` line."""
    line = next(line for line in _fixed_bed_text().splitlines() if line.startswith(f"# {line_name}:"))
    flume = {}
    for item in line.partition(":")[2].split():
        name, _, value = item.partition("=")
        try:
            flume[name] = float(value)
        except ValueError:
            flume[name] = value
    return flume


def check_fixed_bed_flume(p) -> None:
    """Refuse a flume whose crest for a tailwater is not the measured one: another step, inflow,
    weir or station (InputError naming the parameter and the value measured). The spacing and the
    other numerics may differ: the crest then differs by what the resolution changes."""
    for name, value in fixed_bed_flume().items():
        have = getattr(p, name)
        same = have == value if isinstance(value, str) else math.isclose(have, value, rel_tol=1e-9, abs_tol=1e-12)
        require(same, name, have,
                f"the fixed-bed crests are measured for {name} = {value if isinstance(value, str) else f'{value:g}'} "
                f"only; for this flume search the crest (tailwater_set_by=controller), or measure its crests over "
                f"the fixed bed (python -m tmps.tools.regimes with the same --set) and give one as h_weir with "
                f"h_out=none, or the map to tmps.tools.apron --regimes")


def fixed_bed_crest(target: float, p=None) -> float:
    """The crest for ``target`` over the fixed bed, interpolated linearly between the measured
    tailwaters; a target outside them is refused (InputError naming h_out and the range), and with
    ``p`` a flume other than the one measured (``check_fixed_bed_flume``)."""
    if p is not None:
        check_fixed_bed_flume(p)
    table = fixed_bed_crests()
    low, high = float(table["target_m"][0]), float(table["target_m"][-1])
    require(low - 1e-9 <= target <= high + 1e-9, "h_out", target,
            f"the fixed-bed crests are measured for tailwaters in [{low:g}, {high:g}] m; "
            f"outside them set tailwater_set_by=controller")
    return float(np.interp(target, table["target_m"], table["crest_m"]))


class TailwaterController:
    """Station depth samples in, crest heights out. ``crest`` is where the crest should be now."""

    def __init__(self, p, crest: float, target: float):
        self.p = p
        self.crest = crest
        self.log = []  # (t, mean depth, error, crest, target, mode): mode "control" before the freeze, "hold" after
        self.start(target, 0.0)

    def start(self, target: float, t: float) -> None:
        """Control toward ``target`` from time t; with the fixed-bed crest (``p.fixed_bed_crest``) the
        crest is known: frozen at once, and the hold's first interval ends ``first_control`` after t."""
        self.target, self.t_start = target, t
        self.next_control = t + self.p.first_control
        self.within, self.last_error = 0, None
        self.errors = []  # of this target's intervals
        self.depths = []  # (t, depth) in the current control interval
        self.frozen, self.settled, self.t_frozen = False, None, None
        self.hold_errors = []  # of the intervals after the freeze
        if self.p.fixed_bed_crest:
            self.frozen, self.settled, self.t_frozen = True, True, t

    def retarget(self, target: float, t: float) -> float:
        """A new target from time t: the crest jumps to the one it starts from (the weir equation's,
        or the fixed-bed crest); returns it."""
        self.start(target, t)
        self.crest = self.clamp(self.p.crest_for_target(target))
        return self.crest

    def clamp(self, crest: float) -> float:
        return min(max(crest, self.p.l0), self.p.wall_height - 2 * self.p.l0)

    def add(self, t: float, depth: float):
        """One station depth sample at time t. Returns the new crest when the weir should move, else None."""
        if self.frozen:
            return None
        p = self.p
        # "pi": the second half of the interval, after the pool answered the last move
        error = self._interval_error(t, depth, p.control_interval, "control",
                                     t - 0.5 * p.control_interval if p.controller == "pi" else None)
        if error is None:
            return None
        self.within = self.within + 1 if abs(error) <= p.control_tolerance else 0
        self.errors.append(error)
        last = self.errors[-3:]
        hunting = (p.controller == "pi" and len(last) == 3 and all(abs(e) <= HUNTING_BAND * p.control_tolerance for e in last)
                   and last[0] * last[1] < 0 and last[1] * last[2] < 0)
        if self.within >= 2 or hunting or t >= self.t_start + p.control_max_time:
            self.frozen, self.t_frozen, self.settled = True, t, self.within >= 2 or hunting
            self.next_control = t + p.hold_interval  # the hold's first interval
            return None
        if p.controller == "pi" and abs(error) <= p.control_tolerance:
            self.last_error = error
            return None  # the dead band
        if p.controller == "pi":
            change = p.control_ki * error + p.control_kp * (error - (self.last_error if self.last_error is not None else error))
        else:
            change = p.control_gain * error
        self.last_error = error
        crest = self.clamp(self.crest + change)
        smallest = 0.1 * p.l0 if p.controller == "integral" else min(0.1 * p.l0, 0.5 * p.control_tolerance)
        if abs(crest - self.crest) < smallest:
            return None
        self.crest = crest
        return crest

    def _interval_error(self, t: float, depth: float, period: float, mode: str, since: float = None):
        """One sample into the current interval. At its end (``next_control``): the target less the
        mean depth of its samples (those from ``since`` on, if given), logged as ``mode``, and the
        next interval begins, ``period`` long; before it, None."""
        self.depths.append((t, depth))
        if t < self.next_control:
            return None
        times = np.array([a for a, _ in self.depths])
        depths = np.array([b for _, b in self.depths])
        if since is not None:
            depths = depths[times >= since]
        mean = float(np.mean(depths))
        error = self.target - mean
        self.depths, self.next_control = [], t + period
        self.log.append((t, mean, error, self.crest, self.target, mode))
        return error

    def hold(self, t: float, depth: float):
        """After the freeze, one station depth sample at time t. Returns the new crest when the
        slow correction moves it, else None."""
        p = self.p
        if not self.frozen or p.hold_gain == 0:
            return None
        error = self._interval_error(t, depth, p.hold_interval, "hold", self.next_control - p.hold_interval)
        if error is None:
            return None
        self.hold_errors.append(error)
        if abs(error) <= 0.5 * p.control_tolerance:
            return None
        crest = self.clamp(self.crest + p.hold_gain * error)
        if crest == self.crest:
            return None
        self.crest = crest
        return crest

    def held(self) -> bool:
        """Whether the depth holds the target after the freeze: the last two intervals' means within
        the tolerance (as the freeze asks), or no hold (hold_gain 0)."""
        last = self.hold_errors[-2:]
        return self.p.hold_gain == 0 or (len(last) == 2 and all(abs(e) <= self.p.control_tolerance for e in last))


class WeirPlate:
    """The weir plate's particles, rebuilt with a new crest; fluid in the way is removed (counted in
    ``displaced``, apart from the outflow)."""

    def __init__(self, crest, plate_ids, plate_builder, weir_box):
        self.crest, self.plate_ids, self.plate_builder, self.weir_box = crest, plate_ids, plate_builder, weir_box
        self.displaced = 0

    def move(self, sim, crest) -> None:
        solver = sim.solver
        moved = replace(self.weir_box, y1=crest)
        sim.solids = [moved if box == self.weir_box else box for box in sim.solids]
        self.weir_box = moved
        solver.remove_walls(self.plate_ids)
        plate = self.plate_builder(crest)
        self.displaced += solver.remove_fluid_near(plate.positions, 0.75 * solver.physics.l0)
        self.plate_ids = solver.append(plate.positions, plate.velocities, plate.kinds)
        self.crest = crest
