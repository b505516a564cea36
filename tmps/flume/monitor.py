"""The flume's probe: ``FlumeMonitor`` wires together the measurements of each snapshot
(measurements.py: surface, velocity field, section discharges, station depth, outflow), the
tailwater control (tailwater.py: ``TailwaterController`` turns station depths into crest heights and
``WeirPlate`` rebuilds the plate there) and the regime verdict (regime.py), a post-process of the
measured windows, done when the run finishes.

The monitor runs through phases, once per target tailwater depth (``h_out``, then each of
``h_out_levels`` in turn, as a regime map steps its levels in one continuous run):

- ``spin-up``: the controller moves the crest until the station depth holds the target.
- ``settling``: until the outflow over the weir, averaged over ``steady_window``, is within
  ``steady_tolerance`` of the discharge the inlet delivers (Physics.q_in: rows l0 v_in), and the
  station depth holds the target (the controller's hold: its last two intervals within the tolerance;
  at the latest ``control_max_time`` after the freeze).
- ``averaging`` (the observation): profile, velocity field, discharges and tailwater depth are
  averaged over ``average_time``, and also over each regime.WINDOW of it, whose states give the
  verdict over time. Then the next level starts, or the run ends. The controller's hold keeps the
  crest correcting slowly through settling and the observation (tailwater.py); each regime.WINDOW's
  mean station depth is kept, and the summary gives the largest departure of those means from the
  target (``largest_window_departure_m``).

A run that ends before its steady state (a short ``t_end``, Ctrl-C) still writes its profile,
velocity field and figure, averaged over its last ``average_time`` (kept as ROLLING_BLOCKS blocks),
marked as not steady in the figure and the summary (``"steady": false``).
"""
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
import typing

import numpy as np

from tmps.errors import StopSimulation
from tmps.flume import regime
from tmps.flume.figure import flume_figure
from tmps.flume.measurements import FlumeMeasurements, Sample, Window
from tmps.flume.tailwater import TailwaterController, WeirPlate
from tmps.output.files import write_csv, write_npz
from tmps.probes import Probe
from tmps.rows import Rows

ROLLING_BLOCKS = 10  # the last window of a run that ends unsteady: blocks of average_time / this


PHASES = ("spin-up", "settling", "averaging", "averaged")  # a run's phases, in order


class SeriesRow(typing.NamedTuple):
    """One sample's row of discharge.csv."""

    t: float  # [s]
    phase: str
    station_depth: float  # [m]
    q_inlet: float  # [m^2/s]
    q_below_step: float
    q_station: float
    crest: float  # [m]


@dataclass
class Level:
    """One target tailwater depth of a run and what was measured while it held."""

    target: float  # [m]; None with a fixed weir
    t_start: float
    t_frozen: float = None
    settled: bool = None
    t_steady: float = None
    crest: float = None
    removed_at_steady: int = None  # the outlet's count when the observation began
    # the observation, in regime.WINDOW pieces: those closed, summed, with each one's verdict, and the
    # one being filled (a run's memory then does not grow with its observation)
    closed: Window = None
    states: list = field(default_factory=list)  # the verdicts of the closed pieces that count
    depths: list = field(default_factory=list)  # the mean station depths of the closed pieces that count [m]
    current: Window = None
    hold_moves: int = 0  # crest moves of the hold during the observation

    def pieces(self) -> list:
        return [w for w in (self.closed, self.current) if w is not None]

    def observation(self):
        """The whole observation (its pieces joined), from the steady state on; None before."""
        if self.t_steady is None or not self.pieces():
            return None
        whole = Window.joined(self.pieces())
        whole.t0, whole.removed0 = self.t_steady, self.removed_at_steady
        return whole


class FlumeMonitor(Probe):
    interval = 0.01  # sampling period [s]

    def __init__(self, p, physics, inflow, geometry, crest, plate_ids, plate_builder, weir_box, on_observation=(),
                 body_log=None):
        self.p, self.physics = p, physics
        self.on_observation = tuple(on_observation)  # hooks (sim, t), called once when the first observation begins
        self.body_log = body_log  # the bodies' log, whose start and end poses the figure draws
        self.q_in = physics.q_in  # delivered by the inlet
        self.meter = FlumeMeasurements(p, physics, inflow, geometry)
        self.weir = WeirPlate(crest, plate_ids, plate_builder, weir_box)
        self.controller = TailwaterController(p, crest, p.h_out) if p.h_out is not None else None
        self.targets = list(p.h_out_levels)  # the levels still to come
        self.levels = [Level(target=p.h_out, t_start=0.0)]
        self.phase = "spin-up" if self.controller is not None and not self.controller.frozen else "settling"
        if self.phase == "settling":  # a fixed weir, or the fixed-bed crest: nothing to search
            self.levels[0].t_frozen = 0.0
            self.levels[0].settled = self.controller.settled if self.controller is not None else None
        self.next_steady_check = 0.0
        self.series = Rows()  # per sample: SeriesRow's fields, the phase as its index in PHASES
        self.recent = deque(maxlen=ROLLING_BLOCKS)  # the run's last average_time, for a run that ends unsteady

    @property
    def level(self) -> Level:
        return self.levels[-1]

    def outflow_removed(self, solver) -> int:
        return int(solver.n_removed[None]) - self.weir.displaced

    # ---- the probe ----

    def sample(self, sim, snap):
        solver, t = sim.solver, sim.solver.time
        sample = self.meter.measure(snap, t, self.outflow_removed(solver))
        self.series.append((t, PHASES.index(self.phase), sample.station_depth, sample.q["inlet"], sample.q["below_step"],
                            sample.q["station"], self.weir.crest))
        self.add_to_recent(sample)
        level = self.level
        if self.phase == "spin-up":
            crest = self.controller.add(t, sample.station_depth)
            if crest is not None:
                self.weir.move(sim, crest)
            if self.controller.frozen:
                self.phase, level.t_frozen, level.settled = "settling", t, self.controller.settled
                self.next_steady_check = t + self.p.steady_window
            return
        if self.controller is not None:  # the hold: a slow correction after the freeze
            crest = self.controller.hold(t, sample.station_depth)
            if crest is not None:
                self.weir.move(sim, crest)
                level.hold_moves += self.phase == "averaging"
        if self.phase == "settling":
            if t >= self.next_steady_check:
                self.next_steady_check = t + 0.5 * self.p.steady_window
                if self.steady(t):
                    self.phase, level.t_steady, level.removed_at_steady = "averaging", t, sample.removed
                    if len(self.levels) == 1:
                        for hook in self.on_observation:
                            hook(sim, t)
        elif self.phase == "averaging":
            if level.current is None or t - level.current.t0 >= regime.WINDOW:
                self.close_piece(level)
                level.current = self.meter.new_window(t, sample.removed)
            level.current.add(sample)
            if t - level.t_steady >= self.p.average_time:
                self.end_level(sim, t)

    def counts(self, w: Window) -> bool:
        """Whether a piece of the observation gets a verdict: it covers at least half a regime.WINDOW."""
        return bool(w.samples) and w.t1 - w.t0 >= 0.5 * regime.WINDOW - 1.5 * self.interval

    def last_counted(self, level: Level):
        """The piece of the observation being filled, where it counts; else None."""
        return level.current if level.current is not None and self.counts(level.current) else None

    def close_piece(self, level: Level) -> None:
        """The piece being filled is done: its verdict kept, its sums added to the closed ones'."""
        w, level.current = level.current, None
        if w is None:
            return
        if self.counts(w):
            level.states.append(self.meter.regime_of(w, self.q_in)["verdict"])
            level.depths.append(w.station_sum / w.samples)
        level.closed = w if level.closed is None else Window.joined([level.closed, w])

    def end_level(self, sim, t) -> None:
        self.level.crest = self.weir.crest
        if not self.targets:
            self.phase = "averaged"
            raise StopSimulation(f"steady state averaged over {self.p.average_time:g} s", finished=True)
        target = self.targets.pop(0)
        self.levels.append(Level(target=target, t_start=t))
        self.weir.move(sim, self.controller.retarget(target, t))
        self.phase = "spin-up"
        if self.controller.frozen:  # the fixed-bed crest: nothing to search
            self.phase, self.level.t_frozen, self.level.settled = "settling", t, True
            self.next_steady_check = t + self.p.steady_window

    def steady(self, t) -> bool:
        window = self.p.steady_window
        if not self.meter.outflow_log or t - self.level.t_frozen < window:
            return False
        q = self.meter.q_out_over(t - window, t)
        held = (self.controller is None or self.controller.held()
                or t - self.level.t_frozen >= self.p.control_max_time)
        return abs(q / self.q_in - 1.0) <= self.p.steady_tolerance and held

    def add_to_recent(self, sample: Sample) -> None:
        """Keep the last average_time of the run as ROLLING_BLOCKS blocks (and the block being filled)."""
        t, removed = sample.t, sample.removed
        block = self.p.average_time / ROLLING_BLOCKS
        if not self.recent or t - self.recent[-1].t0 >= block:
            self.recent.append(self.meter.new_window(self.recent[-1].t1 if self.recent else t,
                                                     self.recent[-1].removed1 if self.recent else removed))
        self.recent[-1].add(sample)

    # ---- results: the measured windows post-processed ----

    def level_regime(self, level: Level, whole: Window) -> dict:
        """The regime of a level's observation ``whole``: its time-averaged field, and the verdict
        over its short windows (the last one counts when it covers at least half a regime.WINDOW)."""
        averaged = self.meter.regime_of(whole, self.q_in)
        last = self.last_counted(level)
        states = level.states + ([self.meter.regime_of(last, self.q_in)["verdict"]] if last is not None else [])
        over_time = regime.verdict_over_windows(states, averaged)
        return {**averaged, "averaged_verdict": averaged["verdict"], **over_time}

    def level_figures(self, level: Level, w: Window) -> dict:
        removed = w.removed1 - w.removed0
        t_avg = max(w.t1 - w.t0, 1e-12)
        crest = level.crest if level.crest is not None else self.weir.crest  # None: the level still runs
        last = self.last_counted(level)
        depths = level.depths + ([last.station_sum / last.samples] if last is not None else [])
        departure = max(abs(d - level.target) for d in depths) if depths and level.target is not None else None
        return {"h_out_target_m": level.target, "h_out_m": w.station_sum / w.samples, "crest_m": crest,
                "window_depths_m": depths, "largest_window_departure_m": departure, "hold_moves": level.hold_moves,
                "t_start_s": level.t_start, "t_crest_frozen_s": level.t_frozen, "controller_settled": level.settled,
                "t_steady_s": level.t_steady, "average_from_s": w.t0, "average_window_s": w.t1 - w.t0,
                "q_out_over_q_in": removed * self.p.l0**2 / t_avg / self.q_in}

    def series_rows(self):
        """discharge.csv's rows, as SeriesRow."""
        for t, phase, *rest in self.series:
            yield SeriesRow(t, PHASES[int(phase)], *rest)

    def write(self, out_dir: Path) -> dict:
        out_dir = Path(out_dir)
        p, meter, level = self.p, self.meter, self.level
        log = self.controller.log if self.controller is not None else []
        write_csv(out_dir / "control.csv", ["t_s", "station_depth_m", "error_m", "crest_m", "target_m", "mode"],
                  [(f"{a:.3f}", f"{b:.5f}", f"{c:.5f}", f"{d:.5f}", f"{e:.5f}", mode) for a, b, c, d, e, mode in log])
        write_csv(out_dir / "discharge.csv",
                  ["t_s", "phase", "station_depth_m", "q_inlet_m2s", "q_below_step_m2s", "q_station_m2s", "crest_m"],
                  [(f"{r.t:.3f}", r.phase, f"{r.station_depth:.5f}", f"{r.q_inlet:.5f}", f"{r.q_below_step:.5f}",
                    f"{r.q_station:.5f}", f"{r.crest:.5f}") for r in self.series_rows()])
        out = {"phase_reached": self.phase, "q_in_m2s": self.q_in, "q_in_nominal_m2s": p.q_in, "crest_m": self.weir.crest,
               "controller": ("fixed weir" if self.controller is None else "fixed-bed crest, held" if p.fixed_bed_crest
                              else "target depth"),
               "h_out_target_m": level.target, "controller_settled": level.settled,
               "t_crest_frozen_s": level.t_frozen, "t_steady_s": level.t_steady,
               "fluid_displaced_by_weir_moves": self.weir.displaced}
        if meter.outflow_log and meter.outflow_log[-1][0] > 0:
            t_last = meter.outflow_log[-1][0]
            out["q_out_last_window_m2s"] = meter.q_out_over(max(0.0, t_last - p.steady_window), t_last)
        observed = [(lv, lv.observation()) for lv in self.levels]
        observed = [(lv, whole) for lv, whole in observed if whole is not None and whole.samples > 0]
        regimes = [self.level_regime(lv, whole) for lv, whole in observed]
        out["levels"] = [{**self.level_figures(lv, whole), "regime": r} for (lv, whole), r in zip(observed, regimes)]
        if len(self.levels) > 1 or p.h_out_levels:  # a run of several targets: a table and a figure of each
            self.write_levels(out_dir, out["levels"], [whole for _, whole in observed])
        steady = bool(observed) and observed[-1][0] is level
        window = observed[-1][1] if steady else Window.joined(list(self.recent)) if self.recent else None
        if window is None or window.samples == 0:
            out.update(averaged=False, steady=False)
            return out
        t_avg = meter.outflow_log[-1][0] - window.t0
        q_out = (meter.outflow_log[-1][1] - window.removed0) * p.l0**2 / max(t_avg, 1e-12)
        x, eta, u, v = meter.averaged(window)
        bed = meter.geometry.bed_at(p, x)
        write_csv(out_dir / "profile.csv", ["x_cm", "surface_cm", "depth_cm"],
                  [(f"{100 * a:.1f}", f"{100 * b:.3f}", f"{100 * (b - c):.3f}") for a, b, c in zip(x, eta, bed)])
        xc, yc = meter.cell_centres
        write_npz(out_dir / "velocity.npz", compressed=True, x_m=xc, y_m=yc, u_m_per_s=u, v_m_per_s=v,
                  samples=window.samples, steady=steady, window_s=np.array([window.t0, window.t1]))
        if steady:
            verdict = regimes[-1]
        else:  # no observation: the last window's average alone
            verdict = meter.regime_of(window, self.q_in)
            verdict.update(averaged_verdict=verdict["verdict"], windows=0)
        out.update({
            "averaged": True, "steady": steady, "average_window_s": t_avg,
            "average_from_s": window.t0, "average_samples": window.samples,
            "q_out_m2s": q_out, "q_out_over_q_in": q_out / self.q_in,
            "q_sections_m2s": {name: total / window.samples for name, total in window.section_sums.items()},
            "section_x_m": meter.sections,
            "h_out_m": window.station_sum / window.samples, "station_x_m": p.station_x,
            "regime": verdict,
        })
        title = verdict["verdict"] if steady else (f"NOT STEADY (the run's last {t_avg:.2g} s, phase {self.phase}): "
                                                   f"{verdict['verdict']}")
        blocks = self.body_log.outlines() if self.body_log is not None else ()
        flume_figure(out_dir / "figure.png", p, x, eta, xc, yc, u, v, self.weir.crest, title=title, blocks=blocks)
        return out

    def write_levels(self, out_dir: Path, rows: list, observations: list) -> None:
        """levels.csv (one row per observed level) and a figure of each level's averaged field."""
        states = regime.STATES
        write_csv(out_dir / "levels.csv",
                  ["target_m", "h_out_m", "crest_m", "t_start_s", "t_frozen_s", "average_from_s", "verdict",
                   "averaged_verdict", "windows"] + [f"fraction_{s.replace(' ', '_')}" for s in states],
                  [[f"{r['h_out_target_m']:.4f}", f"{r['h_out_m']:.4f}", f"{r['crest_m']:.4f}", f"{r['t_start_s']:.2f}",
                    f"{r['t_crest_frozen_s']:.2f}", f"{r['average_from_s']:.2f}", r["regime"]["verdict"],
                    r["regime"]["averaged_verdict"], r["regime"]["windows"]]
                   + [f"{r['regime']['window_fractions'][s]:.3f}" for s in states] for r in rows])
        for k, (row, whole) in enumerate(zip(rows, observations)):
            x, eta, u, v = self.meter.averaged(whole)
            xc, yc = self.meter.cell_centres
            flume_figure(out_dir / f"level_{k:02d}_figure.png", replace(self.p, h_out=row["h_out_target_m"]), x, eta, xc, yc, u, v,
                         row["crest_m"], title=f"level {k}: {row['regime']['verdict']} at {100 * row['h_out_m']:.2f} cm")
