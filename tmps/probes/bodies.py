"""Probes of the rigid bodies (tmps/effects/bodies.py): ``BodyLog``, each body's pose, velocity and
forces over time, and ``ReleaseAt``, the hook that lets held bodies move at a given time.

The log measures; it does not judge. A scene that judges its bodies (the apron below the drop:
tmps/flume/apron.py) derives from ``BodyLog`` and adds its verdict in ``judge``.
"""
from collections import deque
from dataclasses import replace

import numpy as np

from tmps.effects.bodies import RigidBodies
from tmps.kinds import Kind
from tmps.output.files import write_csv
from tmps.probes.base import Probe
from tmps.shapes import outline

APPROACH_WINDOW = 1.0  # the flow over a held body is averaged over this long before the release [s]
CREEP_WINDOW = 1.0  # a body's creep: how fast its distance from where it was released grew over the
# observation's last this long [m/s]
HEADER = ["t_s", "id", "x_m", "y_m", "theta_rad", "u_m_per_s", "v_m_per_s", "omega_rad_per_s",
          "fluid_fx_N_per_m", "fluid_fy_N_per_m", "contact_fx_N_per_m", "contact_fy_N_per_m",
          "joints_fx_N_per_m", "joints_fy_N_per_m"]  # bodies.csv; a row of BodyLog.rows has these fields


def creep_rate(times: np.ndarray, distances: np.ndarray, window: float = CREEP_WINDOW):
    """How fast a body's distance from where it was released grew over the last ``window`` s of
    ``times`` [m/s] (negative: it came back); None if fewer than ``window`` s were observed."""
    if len(times) < 2 or times[-1] - times[0] < window - 1e-9:
        return None
    k = int(np.searchsorted(times, times[-1] - window - 1e-9))
    return float((distances[-1] - distances[k]) / (times[-1] - times[k]))


def release_bodies(sim, t: float) -> None:
    """Let the scene's held bodies move from time t on (a hook for the flume's observation)."""
    runtime = sim.solver.runtime(RigidBodies.name)
    if runtime is not None:
        runtime.release(t)


class ReleaseAt(Probe):
    """Releases the scene's held bodies at time ``t`` [s] (a body laid on the floor of a tank waits
    there while the water's pressure settles)."""

    def __init__(self, t: float, interval: float = 0.01):
        self.t, self.interval = t, interval

    def __call__(self, sim) -> None:
        self.sample(sim, None)

    def sample(self, sim, snap) -> None:
        if sim.solver.time >= self.t - 1e-12:
            release_bodies(sim, sim.solver.time)

    def write(self, out_dir) -> dict:
        return {}


class BodyLog(Probe):
    """The scene's bodies, every ``interval`` s: each body's pose, velocity, the water's force (and
    the part of it in the joints) and the contact force, written to ``bodies.csv``. In the summary,
    per body its start (where it was released), end, displacement, largest displacement and turn,
    and how fast it still crept over the observation's last CREEP_WINDOW s; ``judge`` adds a scene's
    verdict. ``bodies.png`` draws each body's displacement from where it was released.

    With ``approach`` (held bodies), also the flow that meets each body while it is held: the mean
    speed of the water in a layer one body size deep above it, over the last APPROACH_WINDOW s before
    the release (a fixed bed of the same shape), in the summary as ``approach_speed_m_per_s``."""

    def __init__(self, interval: float = 0.01, approach: bool = False):
        self.interval = interval
        self.approach = approach
        self.rows = []  # HEADER's fields, per body and sample
        self.shapes = ()  # the scene's Body records
        self.released_at = None
        self.speeds = deque()  # (t, per body the mean water speed above it) while held
        self.approach_speed = None  # per body, frozen at the release

    def __call__(self, sim) -> None:
        if self.approach and self.approach_speed is None:
            self.sample(sim, sim.snapshot())
        else:
            self.sample(sim, None)  # the bodies' state only: no snapshot of the particles

    def sample(self, sim, snap) -> None:
        runtime = sim.solver.runtime(RigidBodies.name)
        self.shapes = runtime.record.bodies
        s = runtime.state()
        t = sim.solver.time
        if snap is not None and runtime.released_at is None:
            self.speeds.append((t, self.speeds_above(snap, s["x"])))
            while self.speeds and self.speeds[0][0] < t - APPROACH_WINDOW - 1e-9:
                self.speeds.popleft()
        if runtime.released_at is not None and self.released_at is None and self.speeds:
            self.approach_speed = np.nanmean(np.array([v for _, v in self.speeds]), axis=0).tolist()
        self.released_at = runtime.released_at
        for b in range(runtime.n_bodies):
            self.rows.append((t, b, *s["x"][b], s["theta"][b], *s["v"][b], s["omega"][b], *s["f_fluid"][b],
                              *s["f_contact"][b], *s["f_joints"][b]))

    def speeds_above(self, snap, centres) -> np.ndarray:
        """Per body, the mean speed of the water in the layer one body size deep above it (NaN: dry)."""
        water = snap["kind"] == Kind.FLUID
        x, v = snap["x"][water].astype(float), snap["v"][water].astype(float)
        speed = np.hypot(v[:, 0], v[:, 1])
        out = np.full(len(self.shapes), np.nan)
        for b, body in enumerate(self.shapes):
            hx, hy = body.half
            cx, cy = centres[b]
            above = (np.abs(x[:, 0] - cx) <= hx) & (x[:, 1] > cy + hy) & (x[:, 1] <= cy + hy + body.size)
            if above.any():
                out[b] = speed[above].mean()
        return out

    # ---- what the log measures ----

    def since_release(self, rows: np.ndarray, b: int):
        """Body b's rows from its release on (none if it was never released), the row it started
        from (its release, or its first row), its distance from there and its turn since."""
        mine = rows[rows[:, 1] == b]
        after = mine[mine[:, 0] >= self.released_at] if self.released_at is not None else mine[:0]
        start = after[0] if len(after) else mine[0]
        away = np.hypot(*(after[:, 2:4] - start[2:4]).T)
        turn = np.abs(after[:, 4] - start[4])
        return after, start, away, turn

    def track(self, rows: np.ndarray, b: int) -> dict:
        """What the log measured of body b."""
        mine = rows[rows[:, 1] == b]
        after, start, away, _ = self.since_release(rows, b)
        shift = np.hypot(*(mine[:, 2:4] - start[2:4]).T)
        return {"id": int(b), "size_m": self.shapes[b].size, "start_m": start[2:4].tolist(), "end_m": mine[-1, 2:4].tolist(),
                "theta_end_rad": float(mine[-1, 4]), "displacement_m": float(shift[-1]),
                "largest_displacement_m": float(shift.max()), "largest_turn_rad": float(np.abs(mine[:, 4] - start[4]).max()),
                "creep_m_per_s": creep_rate(after[:, 0], away),
                "approach_speed_m_per_s": self.approach_speed[b] if self.approach_speed is not None else None}

    def judge(self, rows: np.ndarray, per_body: list) -> dict:
        """A scene's verdict on its bodies, for the summary (none here: the log only measures)."""
        return {}

    def thresholds(self) -> list:
        """(displacement [m], label, line style) drawn across bodies.png: none here."""
        return []

    def write(self, out_dir) -> dict:
        write_csv(out_dir / "bodies.csv", HEADER, [(f"{r[0]:.5f}", r[1], *(f"{v:.6g}" for v in r[2:])) for r in self.rows])
        if not self.rows:
            return {}
        rows = np.array(self.rows, float)
        released = self.released_at
        per_body = [self.track(rows, b) for b in np.unique(rows[:, 1]).astype(int)]
        self.figure(out_dir / "bodies.png", rows)
        creeps = [b["creep_m_per_s"] for b in per_body if b["creep_m_per_s"] is not None]
        return {"bodies": {"count": len(per_body), "released_at_s": released,
                           "observed_s": float(rows[-1, 0] - released) if released is not None else 0.0,
                           "largest_creep_m_per_s": max(creeps) if creeps else None,
                           **self.judge(rows, per_body), "blocks": per_body}}

    def outlines(self) -> list:
        """Each body's outline (corners [m]) at the release and at the end, for the flume's figure."""
        if not self.rows:
            return []
        rows = np.array(self.rows, float)
        t0 = self.released_at if self.released_at is not None else rows[0, 0]
        out = []
        for b, body in enumerate(self.shapes):
            mine = rows[rows[:, 1] == b]
            start = mine[np.searchsorted(mine[:, 0], t0 - 1e-12)] if t0 <= mine[-1, 0] else mine[-1]
            poses = [replace(body, x=float(r[2]), y=float(r[3]), angle=float(r[4])) for r in (start, mine[-1])]
            out.append(tuple(outline(pose) for pose in poses))
        return out

    def figure(self, path, rows) -> None:
        """Each body's displacement from where it was released against time."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t0 = self.released_at if self.released_at is not None else rows[0, 0]
        fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
        for b, body in enumerate(self.shapes):
            mine = rows[(rows[:, 1] == b) & (rows[:, 0] >= t0 - 1e-12)]
            if len(mine):
                shift = np.hypot(*(mine[:, 2:4] - mine[0, 2:4]).T)
                ax.plot(mine[:, 0] - t0, 100 * shift, lw=1, label=f"block {b} (x = {100 * body.x:.1f} cm)")
        for value, label, style in self.thresholds():
            ax.axhline(100 * value, label=label, lw=1, **style)
        ax.set_xlabel("time after the release [s]")
        ax.set_ylabel("displacement of the centre [cm]")
        ax.set_title("bodies: displacement from their place at the release", fontsize=10)
        if len(self.shapes) <= 20:
            ax.legend(fontsize=7, ncol=2, loc="upper left")
        fig.savefig(path, dpi=110)
        plt.close(fig)
