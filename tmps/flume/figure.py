"""Figures in the paper's style (its Figs. 1 and 2): the time-averaged water surface on top, the
time-averaged velocity vectors below, x from the step face in cm. Drawn with matplotlib (Agg)."""
from pathlib import Path

import numpy as np

from tmps.output.files import save_figure


def flume_figure(path: Path, p, x, eta, xc, yc, u, v, crest, title="", blocks=()):
    """The averaged surface (top) and velocity field (bottom) of a flume run; ``blocks``: each
    block's (corners at the start, corners at the end) [m], drawn on both panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x_lo, x_hi = 100 * x[0], 100 * (p.weir_x + p.plate_thickness)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(12, 6.5), sharex=True, constrained_layout=True)
    for ax in (top, bottom):
        bed_x = [x_lo, 0, 0, 100 * p.weir_x, 100 * p.weir_x, x_hi, x_hi]
        bed_y = [100 * p.h_step, 100 * p.h_step, 0, 0, 100 * crest, 100 * crest, 0]
        ax.fill_between([x_lo, 0], -2, 100 * p.h_step, color="0.6", lw=0)
        ax.fill_between([0, x_hi], -2, 0, color="0.6", lw=0)
        ax.fill_between([100 * p.weir_x, x_hi], 0, 100 * crest, color="0.6", lw=0)
        ax.plot(bed_x, bed_y, color="0.3", lw=1)
        ax.set_ylabel("y [cm]")
        ax.set_ylim(-2, 100 * max(np.nanmax(eta), p.h_step + p.h_in) + 4)
        ax.axvline(100 * p.station_x, color="0.5", ls=":", lw=1)
        for k, (start, end) in enumerate(blocks):
            ax.fill(*(100 * np.asarray(start)).T, facecolor="none", edgecolor="0.2", ls="--", lw=0.8,
                    label="blocks at the release" if k == 0 and ax is top else None)
            ax.fill(*(100 * np.asarray(end)).T, facecolor="tab:red", alpha=0.6, edgecolor="tab:red", lw=0.8,
                    label="blocks at the end" if k == 0 and ax is top else None)
    top.plot(100 * x, 100 * eta, color="tab:blue", lw=1.5, label="time-averaged water surface")
    if p.h_out is not None:
        top.axhline(100 * p.h_out, color="tab:orange", ls="--", lw=1, label=f"target tailwater {100 * p.h_out:.2f} cm")
    top.legend(loc="upper right", fontsize=8)
    top.set_title(f"{title}: q = {1e4 * p.q_in:.0f} cm²/s, step {100 * p.h_step:.0f} cm, weir crest "
                  f"{100 * crest:.2f} cm (dotted: station)", fontsize=10)
    X, Y = np.meshgrid(100 * xc, 100 * yc, indexing="ij")
    stride = (slice(None, None, 2), slice(None, None, 1))
    wet = np.isfinite(u)
    speed = np.hypot(np.nan_to_num(u), np.nan_to_num(v))
    q = bottom.quiver(X[stride][wet[stride]], Y[stride][wet[stride]], u[stride][wet[stride]], v[stride][wet[stride]],
                      speed[stride][wet[stride]], cmap="viridis", scale=25, width=0.0015)
    fig.colorbar(q, ax=bottom, label="|u| [m/s]", shrink=0.9)
    bottom.set_xlabel("x from the step face [cm]")
    bottom.set_xlim(x_lo, x_hi)
    save_figure(fig, path, dpi=110)
