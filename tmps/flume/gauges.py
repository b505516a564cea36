"""Gauges a scene declares: water-level gauges at given x, and point probes of velocity and
pressure at given (x, y); each a CSV time series with its units in the header, and a plot.

Water level at x: the top (centre + l0/2) of the highest water-body particle (n >= 0.5 n0, as the
flume's surface) within half a profile bin of x, above the scene's bed there; NaN while no water
is there. Point probe at (x, y): the mean of the fluid particles within r_e of the point,
weighted with (1 - r / r_e)^2 (finite at r = 0, unlike w of eq. (6), so that no single particle's
noisy pressure dominates; NaN while none is within r_e). Files: ``gauges.csv`` (t_s, then
``level_x<X>m_m`` per gauge), ``point_probes.csv`` (t_s, then ``u_<P>_m_per_s``, ``v_<P>_m_per_s``,
``p_<P>_Pa`` per point), ``gauges.png``.
"""
from pathlib import Path

import numpy as np

from tmps.flume.regime import BIN
from tmps.kinds import Kind
from tmps.output.files import save_figure, write_csv
from tmps.probes import BODY_N_RATIO, Probe
from tmps.rows import Rows

GAUGE_HALF_WIDTH = 0.5 * BIN  # [m]: half of the flume's profile bin


def flat_bed(x) -> float:
    """The bed of a tank: y = 0."""
    return 0.0


class Gauges(Probe):
    def __init__(self, x_levels, points, physics, bed_at, interval=0.01):
        self.x_levels = tuple(float(x) for x in x_levels)
        self.points = tuple((float(x), float(y)) for x, y in points)
        self.l0, self.re, self.n0 = physics.l0, physics.re, physics.n0
        self.bed_at = bed_at  # x -> bed elevation [m]
        self.interval = interval
        self.rows, self.point_rows = Rows(), Rows()  # (t, level per gauge); (t, u, v, p per point)

    def sample(self, sim, snap):
        t = sim.solver.time
        kind = snap["kind"]
        x = snap["x"].astype(np.float64)
        body = ((kind == Kind.FLUID) | (kind == Kind.INFLOW)) & (snap["n"] >= BODY_N_RATIO * self.n0)
        levels = []
        for xg in self.x_levels:
            near = body & (np.abs(x[:, 0] - xg) <= max(GAUGE_HALF_WIDTH, 0.5 * self.l0))
            levels.append(float(x[near, 1].max()) + 0.5 * self.l0 - float(self.bed_at(xg)) if near.any() else np.nan)
        self.rows.append((t, *levels))
        if self.points:
            fluid = kind == Kind.FLUID
            xf, vf, pf = x[fluid], snap["v"][fluid].astype(np.float64), snap["p"][fluid].astype(np.float64)
            values = []
            for px, py in self.points:
                r = np.hypot(xf[:, 0] - px, xf[:, 1] - py)
                inside = (r > 0) & (r < self.re)
                weight = np.where(inside, (1.0 - r / self.re) ** 2, 0.0)
                total = weight.sum()
                if total > 0:
                    values += [float(weight @ vf[:, 0] / total), float(weight @ vf[:, 1] / total),
                               float(weight @ pf / total)]
                else:
                    values += [np.nan] * 3
            self.point_rows.append((t, *values))

    def write(self, out_dir: Path) -> dict:
        out_dir = Path(out_dir)
        if not self.rows:
            return {}
        names = [f"level_x{xg:g}m_m" for xg in self.x_levels]
        write_csv(out_dir / "gauges.csv", ["t_s"] + names,
                  [(f"{r[0]:.4f}", *(f"{v:.5f}" for v in r[1:])) for r in self.rows])
        out = {"gauges_x_m": list(self.x_levels), "gauge_samples": len(self.rows)}
        data = self.rows.array()
        half = data[:, 0] >= 0.5 * data[-1, 0]
        with np.errstate(all="ignore"):
            out["gauge_mean_level_second_half_m"] = [float(np.nanmean(data[half, k + 1])) if np.isfinite(
                data[half, k + 1]).any() else None for k in range(len(self.x_levels))]
        if self.points:
            labels = [f"x{px:g}_y{py:g}m" for px, py in self.points]
            header = ["t_s"] + [f"{q}_{lab}_{unit}" for lab in labels for q, unit in
                                (("u", "m_per_s"), ("v", "m_per_s"), ("p", "Pa"))]
            write_csv(out_dir / "point_probes.csv", header,
                      [(f"{r[0]:.4f}", *(f"{v:.6g}" for v in r[1:])) for r in self.point_rows])
            out["point_probes_m"] = [list(pt) for pt in self.points]
        self.plot(out_dir / "gauges.png", data, names)
        return out

    def plot(self, path: Path, data, names) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        rows = 1 + (1 if self.points else 0)
        fig, axes = plt.subplots(rows, 1, figsize=(10, 3.2 * rows), sharex=True, constrained_layout=True, squeeze=False)
        ax = axes[0, 0]
        for k, xg in enumerate(self.x_levels):
            ax.plot(data[:, 0], 100 * data[:, k + 1], lw=1, label=f"x = {100 * xg:g} cm")
        ax.set_ylabel("water level above the bed [cm]")
        ax.legend(fontsize=8, ncol=4)
        if self.points:
            pts = self.point_rows.array()
            ax = axes[1, 0]
            for k, (px, py) in enumerate(self.points):
                ax.plot(pts[:, 0], pts[:, 1 + 3 * k], lw=1, label=f"u at ({100 * px:g}, {100 * py:g}) cm")
            ax.set_ylabel("u [m/s]")
            ax.legend(fontsize=8, ncol=3)
        axes[-1, 0].set_xlabel("t [s]")
        save_figure(fig, path, dpi=100)
