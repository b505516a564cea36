"""The tailwater controller over a whole run, checked: the undular flume at l0 = 10 mm searching
two targets in turn from the weir equation (10.92 cm, then 13.87 cm, as a regime map sets them),
each held through an 8 s observation. 90 s simulated: about 10 minutes on a fast core, 35 on a
slow one, hence a command and not a test (the controller's rules have their unit tests in
``tests/test_flume.py``).

    python -m tmps.tools.controller_check [--out renders/controller_check] [--existing]

It runs ``python -m tmps undular`` with the settings below, then judges ``summary.json``,
``control.csv`` and ``levels.csv`` against the criteria (each printed with its figure), and exits
1 if any fails. ``--existing`` judges a run already in ``--out``.

Criteria, per level: the crest froze (two intervals within 1 mm, or three alternating within
2 mm) within 25 s of the level's start; no swing after the weir equation's start beyond 7 mm;
the observed mean within 1 mm of the target; the observation began once two of the hold's
intervals were within 1 mm. At l0 = 10 mm the station wanders by millimetres, so when the crest
freezes is drawn by round-off (under four summation orders of one step: 10.0-22.1 s for 10.92 cm,
14.1-20.0 s for 13.87 cm)."""
import argparse
import json
from pathlib import Path
import subprocess
import sys

import numpy as np

TARGETS = (0.1092, 0.1387)
SETTINGS = ["l0=0.01", f"h_out={TARGETS[0]}", f"h_out_levels={TARGETS[1]}", "h_init=none", "average_time=8"]
T_END = 90.0


def judge(out: Path) -> list:
    """(criterion, figure, passed) for the run in ``out``."""
    from tmps.flume import regime

    summary = json.loads((out / "summary.json").read_text())
    probes = summary["probes"]
    rows = [("the run reached its observation at both levels",
             f"{probes.get('phase_reached')}, {len(probes.get('levels', []))} levels",
             probes.get("phase_reached") == "averaged" and len(probes.get("levels", [])) == 2)]
    if not rows[0][2]:
        return rows
    control = np.genfromtxt(out / "control.csv", delimiter=",", names=True, dtype=None, encoding=None)
    for level, target in zip(probes["levels"], TARGETS):
        name = f"{100 * target:.2f} cm"
        mine = control[control["target_m"] == target]
        before, held = mine[mine["mode"] == "control"], mine[mine["mode"] == "hold"]
        frozen = level["t_crest_frozen_s"] - level["t_start_s"]
        swing = float(np.abs(before["station_depth_m"][1:] - target).max()) if len(before) > 1 else 0.0
        ahead = held[held["t_s"] <= level["t_steady_s"] + 5e-4]  # control.csv's times have 3 decimals
        rows += [
            (f"{name}: the crest froze by the tolerance within 25 s", f"{frozen:.1f} s",
             level["controller_settled"] and frozen <= 25.0),
            (f"{name}: the freezing interval within 1 mm", f"{1000 * (before['station_depth_m'][-1] - target):+.2f} mm",
             abs(before["station_depth_m"][-1] - target) <= 0.001),
            (f"{name}: the weir equation's start within 10 mm",
             f"{1000 * (before['station_depth_m'][0] - target):+.2f} mm", abs(before["station_depth_m"][0] - target) <= 0.010),
            (f"{name}: no swing over 7 mm after the start", f"{1000 * swing:.2f} mm", swing <= 0.007),
            (f"{name}: held through the observation, mean within 1 mm", f"{1000 * (level['h_out_m'] - target):+.2f} mm",
             abs(level["h_out_m"] - target) <= 0.001),
            (f"{name}: the observation began after two held intervals within 1 mm",
             f"{len(ahead)} intervals, last two {np.round(1000 * ahead['error_m'][-2:], 2).tolist()} mm",
             len(ahead) >= 2 and bool(np.all(np.abs(ahead["error_m"][-2:]) <= 0.001))),
            (f"{name}: eight 1 s windows and a verdict", f"{level['regime']['windows']}, {level['regime']['verdict']}",
             level["regime"]["windows"] == 8 and level["regime"]["verdict"] in regime.VERDICTS),
        ]
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.controller_check", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("renders/controller_check"))
    ap.add_argument("--existing", action="store_true", help="judge the run already in --out")
    args = ap.parse_args(argv)
    if not args.existing:
        cmd = [sys.executable, "-m", "tmps", "undular", *sum((["--set", s] for s in SETTINGS), []),
               "--t-end", str(T_END), "--no-video", "--out", str(args.out)]
        print(" ".join(cmd[1:]), flush=True)
        done = subprocess.run(cmd)
        if done.returncode != 0:
            print(f"the run failed (exit {done.returncode})")
            return 1
    rows = judge(args.out)
    for criterion, figure, passed in rows:
        print(f"{'pass' if passed else 'FAIL'}  {criterion}: {figure}")
    return 0 if all(passed for _, _, passed in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
