"""Record the figures that tests/test_same_results.py compares the step with.

    python tests/record_step_reference.py OUT.npz OUT.json
    python tests/record_step_reference.py --fp64 OUT_F64.npz
    python tests/record_step_reference.py [--fp64] --reference-settings ...   (today's code, the reference's settings)

Short runs (SHORT, f32): each scene for about 100 steps through ``run_scene``; the final positions
and velocities by particle id come from the run's own checkpoint. Long runs (LONG, f32): the dam
break to T = 3.2 and three seconds of the coarse plunging flume; the figures a user reads from
their summaries and probe files. With --fp64 only the short runs, in f64.

The reference in tests/data/ was recorded with this script on the step before the neighbour
lists, which re-binned the particles by cell every step. The spread that a change of
summation order alone causes was measured on that step too, by running this script with the
neighbour sums taken in three other orders (rows of cells in reverse; particles within a cell in
descending slot order; both) and taking the largest difference of each figure from the reference
(tests/data/step_reference.json, key "spread").
"""
import json
from pathlib import Path
import sys
import tempfile

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"

# name: (scene file, --set assignments, simulated time of about 100 steps)
SHORT = {
    "dam_break": ("dam_break.py", ["l0=0.005"], 0.01),
    "plunging": ("plunging.py", ["l0=0.01"], 0.01),
    "block_drop_guard_collision": ("block_drop.py", ["l0=0.01"], 0.01),
    "poiseuille_periodic": ("poiseuille.py", [], 0.01),
}
LONG_DAM_BREAK = ("dam_break.py", ["l0=0.005", "t_end=0.27"])
LONG_FLUME = ("plunging.py", ["l0=0.01", "t_end=3"])
FLUME_DEPTH_WINDOW = (2.0, 3.0)  # the station depth is averaged over this window [s]
# what today's code needs to run what the reference's step ran: its tailwater controller searched the crest
# (today's "integral" one), its station depth the mean over 2 cm, and its crest fixed once frozen (no hold)
REFERENCE_SETTINGS = ("tailwater_set_by=controller", "controller=integral", "station_reach=0.02", "hold_gain=0")


def run(scene_file, assignments, out, checkpoint_every=None):
    from tmps.runner import run_scene
    from tmps.scene import load_scene

    scene = load_scene(SCENES / scene_file, assignments)
    return scene, run_scene(scene, out, video=False, checkpoint_every=checkpoint_every)


def short_states(work: Path, flume_sets=()) -> dict:
    arrays = {}
    for name, (scene_file, sets, t_end) in SHORT.items():
        out = work / name
        extra = list(flume_sets) if scene_file == "plunging.py" else []
        _, summary = run(scene_file, sets + extra + [f"t_end={t_end}"], out, checkpoint_every=t_end)
        with np.load(out / "checkpoint.npz") as npz:
            order = np.argsort(npz["particle_id"])
            arrays[f"{name}_id"] = npz["particle_id"][order]
            arrays[f"{name}_x"] = npz["particle_x"][order]
            arrays[f"{name}_v"] = npz["particle_v"][order]
            arrays[f"{name}_steps"] = np.array(summary["steps"])
    return arrays


def common_figures(summary) -> dict:
    return {"ledger_created": summary["ledger"]["created"], "ledger_removed": summary["ledger"]["removed"],
            "ledger_present": summary["ledger"]["present"], "ledger_balanced": summary["ledger"]["balanced"],
            "min_n_over_n0": summary["min_n_over_n0"], "max_n_over_n0": summary["max_n_over_n0"],
            "max_speed_m_per_s": summary["max_speed_m_per_s"], "steps": summary["steps"]}


def long_figures(work: Path, flume_sets=()) -> dict:
    """``flume_sets``: more assignments for the flume, e.g. the controller the reference ran with."""
    _, dam = run(*LONG_DAM_BREAK, work / "dam_break_long")
    figures = {"dam_break": {**common_figures(dam), "front_reference_T": dam["probes"]["front_reference_T"],
                             "front_simulated_Z": dam["probes"]["front_simulated_Z"]}}
    out = work / "flume_long"
    _, flume = run(LONG_FLUME[0], LONG_FLUME[1] + list(flume_sets), out)
    table = np.genfromtxt(out / "discharge.csv", delimiter=",", names=True, dtype=None, encoding=None)
    t0, t1 = FLUME_DEPTH_WINDOW
    window = (table["t_s"] >= t0) & (table["t_s"] <= t1)
    figures["flume"] = {**common_figures(flume),
                        "station_depth_mean_m": float(np.mean(table["station_depth_m"][window])),
                        "crest_m": flume["probes"]["crest_m"],
                        "q_out_last_window_m2s": flume["probes"]["q_out_last_window_m2s"]}
    return figures


def main(argv) -> int:
    fp64 = "--fp64" in argv
    flume_sets = REFERENCE_SETTINGS if "--reference-settings" in argv else ()
    paths = [a for a in argv if not a.startswith("--")]
    from tmps import runtime

    runtime.init("cpu", fp64)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        np.savez_compressed(paths[0], **short_states(work, flume_sets))
        if not fp64:
            Path(paths[1]).write_text(json.dumps(long_figures(work, flume_sets), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
