"""Hydraulic measurement and control of a flume run: tailwater controller, steady-state rule,
time-averaged surface profile, velocity field and discharges, and the regime verdict.

``FlumeMonitor`` is a probe (see probes.py) that runs through phases:

- ``spin-up``: with a target tailwater depth the crest starts where the weir equation puts it
  (``flume.weir_head``), and every ``control_interval`` it moves by a PI step on the depth error
  e (measured, averaged over the second half of the interval, after the pool has answered the last
  move): kp (e - e_last) + ki e, clamped to the flume (the step form has no integral to wind up).
  With ``controller = "integral"`` it moves by ``control_gain`` e from the broad-crested estimate.
  It freezes once the error has stayed within ``control_tolerance`` for two intervals, or at
  ``control_max_time``.
- ``settling``: until the outflow over the weir, averaged over ``steady_window``, is within
  ``steady_tolerance`` of the discharge the inlet delivers (Physics.q_in: rows l0 v_in).
- ``averaging``: profile, velocity field, discharges and tailwater depth are averaged over
  ``average_time``; then the run ends.

A run that ends before its steady state (a short ``t_end``, Ctrl-C) still writes its profile,
velocity field and figure, averaged over its last ``average_time`` (kept as ROLLING_BLOCKS blocks),
marked as not steady in the figure and the summary (``"steady": false``).
"""
from collections import deque
from dataclasses import replace
import math
from pathlib import Path

import numpy as np

from tmps.files import atomic_path
from tmps.kinds import Kind
from tmps.probes import write_csv
from tmps.simulation import StopSimulation

BIN = 0.01  # profile bins and velocity cells [m]
BODY_N_RATIO = 0.5  # water-body particles: n / n0 at least this (as in probes.SurgeFront)
ROLLING_BLOCKS = 10  # the last window of a run that ends unsteady: blocks of average_time / this


class Window:
    """Sums over a window of samples of the time-averaged surface, velocity field, section
    discharges and station depth, with the outlet's count at the window's ends."""

    def __init__(self, n_bins, origin, shape, sections, t0, removed0):
        self.origin = origin  # the velocity grid's lower left corner
        self.eta_sum, self.eta_hits = np.zeros(n_bins), np.zeros(n_bins)
        self.u_sum, self.v_sum, self.hits = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self.section_sums = dict.fromkeys(sections, 0.0)
        self.station_sum, self.samples = 0.0, 0
        self.t0 = self.t1 = t0
        self.removed0 = self.removed1 = removed0

    def add(self, eta, xy, v, q, h_station, t, removed):
        """One sample: ``xy``, ``v`` of the fluid."""
        seen = np.isfinite(eta)
        self.eta_sum[seen] += eta[seen]
        self.eta_hits[seen] += 1
        i = np.floor((xy[:, 0] - self.origin[0]) / BIN).astype(int)
        j = np.floor((xy[:, 1] - self.origin[1]) / BIN).astype(int)
        ok = (i >= 0) & (i < self.u_sum.shape[0]) & (j >= 0) & (j < self.u_sum.shape[1])
        np.add.at(self.u_sum, (i[ok], j[ok]), v[ok, 0])
        np.add.at(self.v_sum, (i[ok], j[ok]), v[ok, 1])
        np.add.at(self.hits, (i[ok], j[ok]), 1)
        for name, value in q.items():
            self.section_sums[name] += value
        self.station_sum += h_station
        self.samples += 1
        self.t1, self.removed1 = t, removed

    @classmethod
    def joined(cls, windows):
        """One window over consecutive windows."""
        first = windows[0]
        out = cls(len(first.eta_sum), first.origin, first.u_sum.shape, first.section_sums, first.t0, first.removed0)
        for w in windows:
            for name in ("eta_sum", "eta_hits", "u_sum", "v_sum", "hits", "station_sum", "samples"):
                setattr(out, name, getattr(out, name) + getattr(w, name))
            for key, value in w.section_sums.items():
                out.section_sums[key] += value
        out.t1, out.removed1 = windows[-1].t1, windows[-1].removed1
        return out


class FlumeMonitor:
    interval = 0.01  # sampling period [s]

    def __init__(self, p, physics, inflow, geometry, crest, plate_ids, plate_builder, weir_box):
        self.p, self.physics, self.inflow, self.geometry = p, physics, inflow, geometry
        self.weir_box = weir_box  # the plate's Box among the run's solids
        self.l0 = p.l0
        self.n0 = physics.n0
        self.q_in = physics.q_in  # delivered by the inlet
        self.crest, self.plate_ids, self.plate_builder = crest, plate_ids, plate_builder
        self.controlled = p.h_out is not None
        self.phase = "spin-up" if self.controlled else "settling"
        self.t_frozen = None if self.controlled else 0.0
        self.settled = None
        self.t_steady = self.t_averaged_from = None
        self.next_control = p.first_control
        self.next_steady_check = 0.0
        self.within = 0
        self.last_error = None
        self.station_depths = []  # (t, depth) samples in the current control interval
        self.control_log = []  # (t, mean depth, error, crest)
        self.outflow_log = []  # (t, particles removed through the outlet so far)
        self.displaced = 0  # fluid removed by weir rebuilds (not outflow)
        self.series = []  # (t, phase, station depth, q sections ...)
        # averaging: the steady window, and the last blocks of the run for one that ends unsteady
        self.edges = np.arange(inflow.x_end, p.weir_x + 1e-9, BIN)
        self.gx = np.arange(-0.1, p.weir_x + 1e-9, BIN)
        self.gy = np.arange(0.0, p.wall_height + 1e-9, BIN)
        self.sections = {"inlet": inflow.x_end + 2 * p.re_over_l0 * p.l0, "below_step": 0.6 * p.station_x,
                         "station": p.station_x}
        self.steady_window = None
        self.recent = deque(maxlen=ROLLING_BLOCKS)

    # ---- measurements on one snapshot ----

    def surface(self, x, y, body):
        """Surface elevation per profile bin: the top of the highest water-body particle (NaN: dry)."""
        b = np.floor((x[body] - self.edges[0]) / BIN).astype(int)
        ok = (b >= 0) & (b < len(self.edges) - 1)
        eta = np.full(len(self.edges) - 1, -np.inf)
        np.maximum.at(eta, b[ok], y[body][ok] + 0.5 * self.l0)
        eta[~np.isfinite(eta)] = np.nan
        return eta

    def depth_at(self, eta, x_station):
        centres = 0.5 * (self.edges[1:] + self.edges[:-1])
        near = np.abs(centres - x_station) <= BIN
        bed = float(self.geometry.bed_at(self.p, x_station))
        values = eta[near]
        return float(np.nanmean(values)) - bed if np.isfinite(values).any() else 0.0

    def section_discharge(self, x, u, water, x_section):
        """Unit-width discharge through x_section: sum of u l0^2 over a window 3 l0 wide, divided by it."""
        half = 1.5 * self.l0
        inside = water & (np.abs(x - x_section) < half)
        return float(u[inside].sum()) * self.l0**2 / (2 * half)

    def outflow_removed(self, solver) -> int:
        return int(solver.n_removed[None]) - self.displaced

    # ---- the probe ----

    def sample(self, sim, snap):
        solver, t = sim.solver, sim.solver.time
        x, y = snap["x"][:, 0].astype(float), snap["x"][:, 1].astype(float)
        u = snap["v"][:, 0].astype(float)
        kind = snap["kind"]
        water = (kind == Kind.FLUID) | (kind == Kind.INFLOW)
        body = (kind == Kind.FLUID) & (snap["n"] >= BODY_N_RATIO * self.n0)
        eta = self.surface(x, y, body)
        h_station = self.depth_at(eta, self.p.station_x)
        removed = self.outflow_removed(solver)
        self.outflow_log.append((t, removed))
        q = {name: self.section_discharge(x, u, water, xs) for name, xs in self.sections.items()}
        self.series.append((t, self.phase, h_station, q["inlet"], q["below_step"], q["station"], self.crest))

        fluid = kind == Kind.FLUID
        sample = (eta, snap["x"][fluid].astype(float), snap["v"][fluid].astype(float), q, h_station, t, removed)
        self.add_to_recent(sample)
        if self.phase == "spin-up":
            self.station_depths.append((t, h_station))
            if t >= self.next_control:
                self.control(sim, t)
        elif self.phase == "settling":
            if t >= self.next_steady_check:
                self.next_steady_check = t + 0.5 * self.p.steady_window
                if self.steady(t):
                    self.phase, self.t_steady, self.t_averaged_from = "averaging", t, t
                    self.steady_window = self.new_window(t, removed)
        elif self.phase == "averaging":
            self.steady_window.add(*sample)
            if t - self.t_averaged_from >= self.p.average_time:
                self.phase = "averaged"
                raise StopSimulation(f"steady state averaged over {self.p.average_time:g} s", finished=True)

    def control(self, sim, t):
        p = self.p
        times = np.array([a for a, _ in self.station_depths])
        depths = np.array([b for _, b in self.station_depths])
        if p.controller == "pi":  # the second half of the interval: after the pool answered the last move
            depths = depths[times >= t - 0.5 * p.control_interval]
        mean = float(np.mean(depths))
        error = p.h_out - mean
        self.station_depths = []
        self.next_control = t + p.control_interval
        self.within = self.within + 1 if abs(error) <= p.control_tolerance else 0
        self.control_log.append((t, mean, error, self.crest))
        if self.within >= 2 or t >= p.control_max_time:
            self.phase, self.t_frozen, self.settled = "settling", t, self.within >= 2
            self.next_steady_check = t + p.steady_window
            return
        if p.controller == "pi":
            change = p.control_ki * error + p.control_kp * (error - (self.last_error if self.last_error is not None else error))
        else:
            change = p.control_gain * error
        self.last_error = error
        crest = min(max(self.crest + change, self.l0), p.wall_height - 2 * self.l0)
        smallest = 0.1 * self.l0 if p.controller == "integral" else min(0.1 * self.l0, 0.5 * p.control_tolerance)
        if abs(crest - self.crest) >= smallest:
            self.move_crest(sim, crest)

    def move_crest(self, sim, crest):
        """Rebuild the weir plate with its crest at ``crest``; fluid in the way is removed (ledger)."""
        solver = sim.solver
        moved = replace(self.weir_box, y1=crest)
        sim.solids = [moved if box == self.weir_box else box for box in sim.solids]
        self.weir_box = moved
        solver.remove_walls(self.plate_ids)
        plate = self.plate_builder(crest)
        self.displaced += solver.remove_fluid_near(plate.positions, 0.75 * self.l0)
        self.plate_ids = solver.append(plate.positions, plate.velocities, plate.kinds)
        self.crest = crest

    def steady(self, t) -> bool:
        window = self.p.steady_window
        if not self.outflow_log or t - self.t_frozen < window:
            return False
        q = self.q_out_over(t - window, t)
        return abs(q / self.q_in - 1.0) <= self.p.steady_tolerance

    def q_out_over(self, t0, t1) -> float:
        times = np.array([a for a, _ in self.outflow_log])
        counts = np.array([b for _, b in self.outflow_log])
        c0, c1 = np.interp(t0, times, counts), np.interp(t1, times, counts)
        return (c1 - c0) * self.l0**2 / max(t1 - t0, 1e-12)

    def new_window(self, t, removed) -> Window:
        return Window(len(self.edges) - 1, (self.gx[0], self.gy[0]), (len(self.gx) - 1, len(self.gy) - 1), self.sections,
                      t, removed)

    def add_to_recent(self, sample) -> None:
        """Keep the last average_time of the run as ROLLING_BLOCKS blocks (and the block being filled)."""
        t, removed = sample[5], sample[6]
        block = self.p.average_time / ROLLING_BLOCKS
        if not self.recent or t - self.recent[-1].t0 >= block:
            self.recent.append(self.new_window(self.recent[-1].t1 if self.recent else t,
                                               self.recent[-1].removed1 if self.recent else removed))
        self.recent[-1].add(*sample)

    # ---- results ----

    def averaged(self, window: Window):
        centres = 0.5 * (self.edges[1:] + self.edges[:-1])
        eta = np.where(window.eta_hits > 0, window.eta_sum / np.maximum(window.eta_hits, 1), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(window.hits > 0, window.u_sum / window.hits, np.nan)
            v = np.where(window.hits > 0, window.v_sum / window.hits, np.nan)
        # a cell counts as wet when it held, on average, a quarter of the particles it holds when full
        per_cell = (BIN / self.l0) ** 2
        wet = window.hits >= 0.25 * per_cell * window.samples
        return centres, eta, np.where(wet, u, np.nan), np.where(wet, v, np.nan)

    def finish(self, out_dir: Path) -> dict:
        out_dir = Path(out_dir)
        p = self.p
        write_csv(out_dir / "control.csv", ["t_s", "station_depth_m", "error_m", "crest_m"],
                  [(f"{a:.3f}", f"{b:.5f}", f"{c:.5f}", f"{d:.5f}") for a, b, c, d in self.control_log])
        write_csv(out_dir / "discharge.csv",
                  ["t_s", "phase", "station_depth_m", "q_inlet_m2s", "q_below_step_m2s", "q_station_m2s", "crest_m"],
                  [(f"{r[0]:.3f}", r[1], f"{r[2]:.5f}", f"{r[3]:.5f}", f"{r[4]:.5f}", f"{r[5]:.5f}", f"{r[6]:.5f}")
                   for r in self.series])
        out = {"phase_reached": self.phase, "q_in_m2s": self.q_in, "q_in_nominal_m2s": p.q_in, "crest_m": self.crest,
               "controller": "target depth" if self.controlled else "fixed weir",
               "h_out_target_m": p.h_out, "controller_settled": self.settled, "t_crest_frozen_s": self.t_frozen,
               "t_steady_s": self.t_steady, "fluid_displaced_by_weir_moves": self.displaced}
        if self.outflow_log and self.outflow_log[-1][0] > 0:
            t_last = self.outflow_log[-1][0]
            out["q_out_last_window_m2s"] = self.q_out_over(max(0.0, t_last - p.steady_window), t_last)
        steady = self.steady_window is not None and self.steady_window.samples > 0
        window = self.steady_window if steady else Window.joined(list(self.recent)) if self.recent else None
        if window is None or window.samples == 0:
            out.update(averaged=False, steady=False)
            return out
        t_avg = self.outflow_log[-1][0] - window.t0
        q_out = (self.outflow_removed_total() - window.removed0) * self.l0**2 / max(t_avg, 1e-12)
        x, eta, u, v = self.averaged(window)
        bed = self.geometry.bed_at(p, x)
        write_csv(out_dir / "profile.csv", ["x_cm", "surface_cm", "depth_cm"],
                  [(f"{100 * a:.1f}", f"{100 * b:.3f}", f"{100 * (b - c):.3f}") for a, b, c in zip(x, eta, bed)])
        xc, yc = 0.5 * (self.gx[1:] + self.gx[:-1]), 0.5 * (self.gy[1:] + self.gy[:-1])
        with atomic_path(out_dir / "velocity.npz") as tmp:
            np.savez_compressed(tmp, x_m=xc, y_m=yc, u_m_per_s=u, v_m_per_s=v, samples=window.samples, steady=steady,
                                window_s=np.array([window.t0, window.t1]))
        regime = classify(p, x, eta, xc, yc, u)
        out.update({
            "averaged": True, "steady": steady, "average_window_s": t_avg,
            "average_from_s": window.t0, "average_samples": window.samples,
            "q_out_m2s": q_out, "q_out_over_q_in": q_out / self.q_in,
            "q_sections_m2s": {name: total / window.samples for name, total in window.section_sums.items()},
            "section_x_m": self.sections,
            "h_out_m": window.station_sum / window.samples, "station_x_m": p.station_x,
            "regime": regime,
        })
        from tmps.figures import flume_figure

        title = regime["verdict"] if steady else (f"NOT STEADY (the run's last {t_avg:.2g} s, phase {self.phase}): "
                                                  f"{regime['verdict']}")
        flume_figure(out_dir / "figure.png", p, x, eta, xc, yc, u, v, self.crest, title=title)
        return out

    def outflow_removed_total(self) -> int:
        return self.outflow_log[-1][1]


# The regime rule's numbers, used by the rule, the summary's keys and its text alike.
REACH = (0.10, 0.50)  # where the layers are compared [m from the step face]
NEAR_BED_DEPTH = 0.02  # the near-bed layer: the lowest this many metres
UPPER_FRACTION = 1.0 / 3.0  # the upper layer: this top fraction of the depth
JET_SPEED = 0.2  # a layer carries the jet when its mean u exceeds this times v_in
MARGIN = 0.1  # ... and exceeds the other layer's by this times v_in
REVERSE_BED_REACH = (0.25, 0.45)  # where the undular jump reverses the bed flow [m]
VORTEX_REACH = (0.15, 0.35)  # where a plunging jet's vortex reverses the upper flow [m]
ROLLER_REACH = (0.0, 0.10)  # where the roller by the step turns the flow over the depth [m]
ROLLER_SPEED = 0.05  # u must exceed +this and fall below -this in one column there [m/s]
JET_SEARCH = (0.0, 0.6)  # where the near-bed speed peak (the jet meeting the bed) is sought [m]
CREST_PROMINENCE = 0.003  # a surface crest stands at least this above its surroundings [m]


def _cm(reach) -> str:
    return f"x{100 * reach[0]:g}_{100 * reach[1]:g}cm"


def classify(p, x, eta, xc, yc, u) -> dict:
    """Which flow formed below the step, from the time-averaged field (numbers kept beside the verdict).

    ``x``, ``eta``: profile bin centres and surface elevation; ``xc``, ``yc``: cell centres of the
    velocity grid, ``u[i, j]`` its x-velocity (NaN where dry). Plunging jet: the main flow runs along
    the bed downstream of the step (near-bed u > JET_SPEED v_in) and faster than the upper layer by
    MARGIN v_in. Undular jump: the main flow rides the surface by the same measures, with reverse
    flow on the bed over REVERSE_BED_REACH. Anything else is transitional.
    """
    v_in = p.v_in
    near_cells = max(1, int(round(NEAR_BED_DEPTH / (yc[1] - yc[0])))) if len(yc) > 1 else 1
    near_bed = np.array([_mean_finite(col[:near_cells]) for col in u])
    depth = np.interp(xc, x, np.nan_to_num(eta, nan=0.0))  # surface elevation over the cell columns
    upper = np.array([_mean_finite(col[(yc > (1.0 - UPPER_FRACTION) * d) & (yc < d)]) for col, d in zip(u, depth)])

    def over(values, reach):
        return values[(xc >= reach[0]) & (xc <= reach[1])]

    bed_flow, top_flow = over(near_bed, REACH), over(upper, REACH)
    bed_u, top_u = _mean_finite(bed_flow), _mean_finite(top_flow)
    jet_on_bed_fraction = float(np.mean(bed_flow > JET_SPEED * v_in)) if len(bed_flow) else 0.0
    surface_jet_fraction = float(np.mean(top_flow > JET_SPEED * v_in)) if len(top_flow) else 0.0
    reverse_above = _min_finite(over(upper, VORTEX_REACH))
    reverse_bed = _min_finite(over(near_bed, REVERSE_BED_REACH))
    near_step = [col for col, xv in zip(u, xc) if ROLLER_REACH[0] <= xv <= ROLLER_REACH[1]]
    roller = bool(any(np.nanmax(c) > ROLLER_SPEED and np.nanmin(c) < -ROLLER_SPEED
                      for c in near_step if np.isfinite(c).any()))
    crests = surface_crests(x, eta, p)
    after = (xc >= JET_SEARCH[0]) & (xc <= JET_SEARCH[1]) & np.isfinite(near_bed)
    jet_x = float(xc[after][np.argmax(near_bed[after])]) if after.any() else None
    flat = eta[(x >= 0.3) & (x <= p.station_x) & np.isfinite(eta)]
    margin = MARGIN * v_in
    plunging = bed_u > JET_SPEED * v_in and bed_u > top_u + margin
    undular = (top_u > JET_SPEED * v_in and top_u > bed_u + margin and reverse_bed is not None and reverse_bed < 0)
    verdict = "plunging jet" if plunging else "undular jump" if undular else "transitional"
    reach, bed_cm = _cm(REACH), f"{100 * NEAR_BED_DEPTH:g} cm"
    third = abs(UPPER_FRACTION - 1.0 / 3.0) < 1e-12
    upper_key, upper_name = ("upper_third", "top third of the depth") if third else (
        f"upper_{UPPER_FRACTION:g}", f"top {UPPER_FRACTION:g} of the depth")
    return {
        "verdict": verdict,
        f"mean_near_bed_u_{reach}_m_per_s": bed_u,
        f"mean_{upper_key}_u_{reach}_m_per_s": top_u,
        f"near_bed_u_above_{JET_SPEED:g}_v_in_fraction_{reach}": jet_on_bed_fraction,
        f"{upper_key}_u_above_{JET_SPEED:g}_v_in_fraction_{reach}": surface_jet_fraction,
        f"min_upper_layer_u_{_cm(VORTEX_REACH)}_m_per_s": reverse_above,
        f"min_near_bed_u_{_cm(REVERSE_BED_REACH)}_m_per_s": reverse_bed,
        f"roller_{_cm(ROLLER_REACH)}": roller,
        "jet_meets_bed_x_cm": None if jet_x is None else 100 * jet_x,
        "surface_crests_x_cm": [100 * c for c in crests],
        "surface_crest_count": len(crests),
        "surface_range_x30cm_to_station_cm": float(100 * (flat.max() - flat.min())) if len(flat) else None,
        "rule": f"over x = {100 * REACH[0]:g}-{100 * REACH[1]:g} cm, near bed = lowest {bed_cm}, upper = "
                f"{upper_name}. plunging: mean near-bed u > {JET_SPEED:g} v_in and above the upper layer's by "
                f"{MARGIN:g} v_in; undular: mean upper u > {JET_SPEED:g} v_in and above the near-bed one by "
                f"{MARGIN:g} v_in, with reverse flow on the bed at x = {100 * REVERSE_BED_REACH[0]:g}-"
                f"{100 * REVERSE_BED_REACH[1]:g} cm; else transitional",
    }


def surface_crests(x, eta, p, prominence=CREST_PROMINENCE):
    """Crests of the averaged surface from x = 5 cm to the station: local maxima (of the surface
    smoothed over 3 cm) whose prominence, the height above the higher of the lowest points between
    them and the next higher surface on either side, is at least ``prominence``."""
    sel = (x >= 0.05) & (x <= p.station_x) & np.isfinite(eta)
    xs, es = x[sel], eta[sel]
    if len(es) < 5:
        return []
    smooth = np.convolve(es, np.ones(3) / 3, mode="valid")
    xs = xs[1:-1]
    crests = []
    for k in range(1, len(smooth) - 1):
        if not (smooth[k] >= smooth[k - 1] and smooth[k] > smooth[k + 1]):
            continue
        left = smooth[:k][::-1]
        right = smooth[k + 1:]
        bases = []
        for side in (left, right):
            higher = np.flatnonzero(side > smooth[k])
            stretch = side[: higher[0]] if len(higher) else side
            bases.append(stretch.min())
        if smooth[k] - max(bases) >= prominence:
            crests.append(float(xs[k]))
    return crests


def _min_finite(values):
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    return float(values.min()) if len(values) else None


def _mean_finite(values):
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    return float(values.mean()) if len(values) else math.nan
