"""What a flume run measures on each snapshot (``FlumeMeasurements.measure``, one ``Sample``), and
the sums over a window of samples that give the time-averaged fields (``Window``): the surface per
profile bin, the velocity field on a grid of regime.BIN cells, the section discharges, the station
depth and the outlet's count."""
from dataclasses import dataclass
import math

import numpy as np

from tmps.flume import regime
from tmps.flume.regime import BIN
from tmps.kinds import Kind
from tmps.probes import BODY_N_RATIO
from tmps.rows import Rows


@dataclass(frozen=True)
class Sample:
    """One snapshot's measurements."""

    t: float  # simulated time [s]
    eta: np.ndarray  # surface elevation per profile bin [m] (NaN: dry)
    fluid_x: np.ndarray  # positions of the fluid particles [m]
    fluid_v: np.ndarray  # their velocities [m/s]
    q: dict  # unit-width discharge through each section, by name [m^2/s]
    station_depth: float  # depth at the station [m]
    removed: int  # particles the outlet has removed so far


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

    def add(self, sample: Sample):
        """One snapshot's measurements."""
        eta, xy, v = sample.eta, sample.fluid_x, sample.fluid_v
        seen = np.isfinite(eta)
        self.eta_sum[seen] += eta[seen]
        self.eta_hits[seen] += 1
        i = np.floor((xy[:, 0] - self.origin[0]) / BIN).astype(int)
        j = np.floor((xy[:, 1] - self.origin[1]) / BIN).astype(int)
        ok = (i >= 0) & (i < self.u_sum.shape[0]) & (j >= 0) & (j < self.u_sum.shape[1])
        np.add.at(self.u_sum, (i[ok], j[ok]), v[ok, 0])
        np.add.at(self.v_sum, (i[ok], j[ok]), v[ok, 1])
        np.add.at(self.hits, (i[ok], j[ok]), 1)
        for name, value in sample.q.items():
            self.section_sums[name] += value
        self.station_sum += sample.station_depth
        self.samples += 1
        self.t1, self.removed1 = sample.t, sample.removed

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


class FlumeMeasurements:
    """What a flume run measures on each snapshot: the surface per profile bin (the top of the
    highest water-body particle), the station depth, section discharges and the fluid's velocities
    for the velocity grid; and the outlet's count over time."""

    def __init__(self, p, physics, inflow, geometry):
        self.p, self.geometry, self.l0 = p, geometry, p.l0
        self.n0 = physics.n0
        self.edges = np.arange(inflow.x_end, p.weir_x + 1e-9, BIN)
        self.gx = np.arange(-0.1, p.weir_x + 1e-9, BIN)
        self.gy = np.arange(0.0, p.wall_height + 1e-9, BIN)
        self.sections = {"inlet": inflow.x_end + 2 * p.re_over_l0 * p.l0, "below_step": 0.6 * p.station_x,
                         "station": p.station_x}
        self.outflow_log = Rows()  # (t, particles removed through the outlet so far)

    def surface(self, x, y, body):
        """Surface elevation per profile bin: the top of the highest water-body particle (NaN: dry)."""
        b = np.floor((x[body] - self.edges[0]) / BIN).astype(int)
        ok = (b >= 0) & (b < len(self.edges) - 1)
        eta = np.full(len(self.edges) - 1, -np.inf)
        np.maximum.at(eta, b[ok], y[body][ok] + 0.5 * self.l0)
        eta[~np.isfinite(eta)] = np.nan
        return eta

    def depth_at(self, eta, x_station):
        """The depth at the station: the mean surface over the profile bins within station_reach / 2."""
        level = regime.surface_at(0.5 * (self.edges[1:] + self.edges[:-1]), eta, x_station, 0.5 * self.p.station_reach)
        return level - float(self.geometry.bed_at(self.p, x_station)) if math.isfinite(level) else 0.0

    def section_discharge(self, x, u, water, x_section):
        """Unit-width discharge through x_section: sum of u l0^2 over a window 3 l0 wide, divided by it."""
        half = 1.5 * self.l0
        inside = water & (np.abs(x - x_section) < half)
        return float(u[inside].sum()) * self.l0**2 / (2 * half)

    def measure(self, snap, t, removed) -> Sample:
        """One snapshot's measurements, for Window.add."""
        x, y = snap["x"][:, 0].astype(float), snap["x"][:, 1].astype(float)
        u = snap["v"][:, 0].astype(float)
        kind = snap["kind"]
        water = (kind == Kind.FLUID) | (kind == Kind.INFLOW)
        body = (kind == Kind.FLUID) & (snap["n"] >= BODY_N_RATIO * self.n0)
        eta = self.surface(x, y, body)
        self.outflow_log.append((t, removed))
        q = {name: self.section_discharge(x, u, water, xs) for name, xs in self.sections.items()}
        fluid = kind == Kind.FLUID
        return Sample(t=t, eta=eta, fluid_x=snap["x"][fluid].astype(float), fluid_v=snap["v"][fluid].astype(float),
                      q=q, station_depth=self.depth_at(eta, self.p.station_x), removed=removed)

    def new_window(self, t, removed) -> Window:
        return Window(len(self.edges) - 1, (self.gx[0], self.gy[0]), (len(self.gx) - 1, len(self.gy) - 1),
                      self.sections, t, removed)

    def q_out_over(self, t0, t1) -> float:
        times, counts = self.outflow_log.column(0), self.outflow_log.column(1)
        c0, c1 = np.interp(t0, times, counts), np.interp(t1, times, counts)
        return (c1 - c0) * self.l0**2 / max(t1 - t0, 1e-12)

    def averaged(self, window: Window):
        """Profile bin centres, mean surface, and the mean u, v on the velocity grid (NaN: dry)."""
        centres = 0.5 * (self.edges[1:] + self.edges[:-1])
        eta = np.where(window.eta_hits > 0, window.eta_sum / np.maximum(window.eta_hits, 1), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(window.hits > 0, window.u_sum / window.hits, np.nan)
            v = np.where(window.hits > 0, window.v_sum / window.hits, np.nan)
        # a cell counts as wet when it held, on average, a quarter of the particles it holds when full
        per_cell = (BIN / self.l0) ** 2
        wet = window.hits >= 0.25 * per_cell * window.samples
        return centres, eta, np.where(wet, u, np.nan), np.where(wet, v, np.nan)

    @property
    def cell_centres(self):
        return 0.5 * (self.gx[1:] + self.gx[:-1]), 0.5 * (self.gy[1:] + self.gy[:-1])

    def regime_of(self, window: Window, q: float) -> dict:
        x, eta, u, _ = self.averaged(window)
        xc, yc = self.cell_centres
        return regime.classify(self.p, q, x, eta, xc, yc, u)
