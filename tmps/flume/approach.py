"""The approach flow as it arrives: ``ApproachProfile`` measures the velocity profile u(y) of the
water at the inlet section, halfway to the step and at the step edge, averaged over the run from
``average_from`` on, and sets it beside the profile the inlet prescribes (tmps.effects.inflow).

A section is a slab 3 l0 wide (as the flume's section discharges); its water particles are binned
by height above the upstream bed in layers of one l0, the inlet's rows. A layer's mean u counts
where it held water in at least a quarter of the samples. Files: ``approach_profile.csv``
(height, prescribed u, measured u at each section) and ``approach_profile.png``. In the summary:
the largest departure of the inlet's measured u from the prescribed one, relative to it, over the
inlet's rows, and each section's upper-third and lower-third mean u, which say where the approach
flow carries its momentum.
"""
from pathlib import Path

import numpy as np

from tmps.kinds import Kind
from tmps.output.files import save_figure, write_csv
from tmps.probes import Probe

SECTIONS = ("inlet", "mid_reach", "step_edge")
EXTRA_LAYERS = 4  # layers above the inlet's rows, for a surface that rises


class ApproachProfile(Probe):
    interval = 0.01

    def __init__(self, inflow, average_from: float = 2.0):
        self.inflow, self.l0 = inflow, inflow.l0
        self.average_from = average_from
        self.prescribed = inflow.row_velocities
        self.x = {"inlet": inflow.x_end + 1.5 * self.l0, "mid_reach": 0.5 * inflow.x_end,
                  "step_edge": -1.5 * self.l0}  # slab centres [m]
        n = inflow.rows + EXTRA_LAYERS
        self.u_sum = {name: np.zeros(n) for name in SECTIONS}
        self.hits = {name: np.zeros(n) for name in SECTIONS}
        self.samples = 0

    def sample(self, sim, snap):
        if sim.solver.time < self.average_from:
            return
        kind = snap["kind"]
        water = (kind == Kind.FLUID) | (kind == Kind.INFLOW)
        x, u = snap["x"][water].astype(float), snap["v"][water, 0].astype(float)
        layer = np.floor((x[:, 1] - self.inflow.bed) / self.l0).astype(int)
        n = len(self.u_sum["inlet"])
        for name in SECTIONS:
            inside = (np.abs(x[:, 0] - self.x[name]) < 1.5 * self.l0) & (layer >= 0) & (layer < n)
            np.add.at(self.u_sum[name], layer[inside], u[inside])
            np.add.at(self.hits[name], layer[inside], 1.0)
        self.samples += 1

    def measured(self, name: str) -> np.ndarray:
        """The mean u of each layer at a section [m/s] (NaN: dry in most samples)."""
        per_sample = 3.0  # particles of a full layer in a slab 3 l0 wide
        wet = self.hits[name] >= 0.25 * per_sample * max(self.samples, 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(wet, self.u_sum[name] / np.maximum(self.hits[name], 1), np.nan)

    @staticmethod
    def thirds(u: np.ndarray) -> tuple:
        """(lower-third, upper-third) mean u of a profile's wet layers [m/s]."""
        wet = u[np.isfinite(u)]
        if len(wet) < 3:
            return None, None
        k = len(wet) // 3
        return float(wet[:k].mean()), float(wet[-k:].mean())

    def write(self, out_dir: Path) -> dict:
        if self.samples == 0:
            return {"approach_samples": 0}
        out_dir = Path(out_dir)
        rows, n = self.inflow.rows, len(self.u_sum["inlet"])
        heights = (np.arange(n) + 0.5) * self.l0
        prescribed = np.concatenate([self.prescribed, np.full(n - rows, np.nan)])
        measured = {name: self.measured(name) for name in SECTIONS}
        write_csv(out_dir / "approach_profile.csv",
                  ["height_above_upstream_bed_m", "u_prescribed_m_per_s"] + [f"u_{name}_m_per_s" for name in SECTIONS],
                  [[f"{h:.5f}"] + ["" if not np.isfinite(v) else f"{v:.5f}" for v in values]
                   for h, *values in zip(heights, prescribed, *(measured[name] for name in SECTIONS))])
        inlet = measured["inlet"][:rows]
        departure = np.abs(inlet - self.prescribed) / self.prescribed
        out = {"approach_profile": self.inflow.profile, "approach_samples": self.samples,
               "approach_from_s": self.average_from, "approach_section_x_m": self.x,
               "approach_inlet_largest_departure": float(np.nanmax(departure)) if np.isfinite(departure).any() else None,
               "approach_inlet_dry_rows": int(np.count_nonzero(~np.isfinite(inlet)))}
        out["approach_thirds_u_m_per_s"] = {"prescribed": self.thirds(self.prescribed),
                                            **{name: self.thirds(u) for name, u in measured.items()}}
        self.figure(out_dir / "approach_profile.png", heights, prescribed, measured)
        return out

    def figure(self, path: Path, heights, prescribed, measured) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5, 4.5), constrained_layout=True)
        ax.plot(prescribed, 100 * heights, "k-", lw=2, label=f"prescribed ({self.inflow.profile})")
        for name, style in zip(SECTIONS, ("o", "^", "s")):
            ax.plot(measured[name], 100 * heights, style + "--", ms=4,
                    label=f"measured at {name.replace('_', ' ')} (x = {100 * self.x[name]:.1f} cm)")
        ax.set_xlabel("u [m/s]")
        ax.set_ylabel("height above the upstream bed [cm]")
        ax.set_title(f"Approach flow, averaged from {self.average_from:g} s ({self.samples} samples)", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        save_figure(fig, path)
