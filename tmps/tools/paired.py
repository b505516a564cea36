"""The step of this tree against the step of an earlier commit, in one process, taking turns.

    python -m tmps.tools.paired --base REV [--scene dam_break] [--l0 0.002] [--chunks 40] [--steps 50]

The speed of this machine drifts by half within minutes, so two benchmark runs minutes apart do
not compare two codes. Here both codes run in the same process on the same scene: the commit's
``tmps`` and ``scenes`` (``git archive REV``) are unpacked into a scratch folder as the package
``tmps_base``, both solvers warm up (the dam break 0.1 s, a flume 1 s of its simulated time), then
they take turns for ``--chunks`` chunks of ``--steps`` steps each, so that both see the same
moments of the machine. Printed: each code's ns per fluid particle-step (wall time and process
time, minimum and median over the chunks), the median of the chunk-by-chunk ratios (this tree over
the commit) and whether the two states (positions, velocities, pressure, number density, kinds)
are the same at the end, and if not, the largest differences of position and velocity. The dam break takes the study's c dt / l0 = 0.3; other scenes their own dt.
The two trees share this tree's packaged data (``tmps/data``).

    python -m tmps.tools.paired --scenes plunging,bed_protection [--set SCENE:NAME=VALUE ...]
                                [--warmup 1.0] [--chunks 20] [--steps 200]

compares two scenes of this tree instead, each as a whole run is (its probes on, no video): both
warm up ``--warmup`` simulated seconds, then take turns chunk by chunk; printed, each one's ns per
fluid particle-step and the median of the chunk ratios (the second over the first). What the
second costs beyond the first, its step and its probes together, in one sitting.
"""
import argparse
import importlib
import io
from pathlib import Path
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time

import tmps
from tmps.scene import SCENES_DIR
from tmps.tools.bench import ACOUSTIC_COURANT

BASE_PACKAGE = "tmps_base"
ROOT = Path(tmps.__file__).resolve().parent.parent  # the git checkout tmps runs from


def unpack_commit(rev: str, into: Path) -> Path:
    """``tmps`` and ``scenes`` of commit ``rev``, their imports renamed to ``tmps_base``."""
    archive = subprocess.run(["git", "archive", rev, "tmps", "scenes"], cwd=ROOT, capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into)
    (into / "tmps").rename(into / BASE_PACKAGE)
    rename = re.compile(r"\b(from|import) tmps\b")
    for path in list((into / BASE_PACKAGE).rglob("*.py")) + list((into / "scenes").glob("*.py")):
        text = path.read_text()
        path.write_text(rename.sub(rf"\1 {BASE_PACKAGE}", text).replace("tmps.", f"{BASE_PACKAGE}."))
    return into


def warmed_solver(package: str, scenes: Path, scene_name: str, l0: float, out: Path):
    scene_module = importlib.import_module(f"{package}.scene")
    runner = importlib.import_module(f"{package}.runner")
    from dataclasses import replace

    path = scenes / f"{scene_name}.py"
    settings = [f"l0={l0}"]
    if scene_name == "dam_break":
        settings.append(f"dt={ACOUSTIC_COURANT * l0 / scene_module.load_scene(path, settings).physics.c}")
    scene = replace(scene_module.load_scene(path, settings), probes=())
    out.mkdir(parents=True, exist_ok=True)
    run = runner.Assembly(scene, out, video=False)
    run.sim.t_end = 0.1 if scene_name == "dam_break" else 1.0
    run.sim.run()
    return run.solver


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.paired", description=__doc__.splitlines()[0])
    ap.add_argument("--base", default=None, help="the commit to compare with (any git revision)")
    ap.add_argument("--scenes", default=None, help="FIRST,SECOND: two scenes of this tree, as whole runs, instead")
    ap.add_argument("--set", dest="assignments", action="append", default=[], metavar="[SCENE:]NAME=VALUE",
                    help="with --scenes: a parameter of both scenes, or of one as SCENE:NAME=VALUE (repeatable)")
    ap.add_argument("--warmup", type=float, default=1.0, help="with --scenes: simulated seconds before the chunks")
    ap.add_argument("--scene", default="dam_break", help="a scene in scenes/, by name")
    ap.add_argument("--l0", type=float, default=None, help="particle spacing [m] (default: the scene's)")
    ap.add_argument("--chunks", type=int, default=40)
    ap.add_argument("--steps", type=int, default=50, help="steps per chunk")
    args = ap.parse_args(argv)
    if args.chunks < 1 or args.steps < 1:
        ap.error("--chunks and --steps must be >= 1")
    if (args.base is None) == (args.scenes is None):
        ap.error("give --base REV (two codes) or --scenes FIRST,SECOND (two scenes of this tree)")
    if args.scenes is not None:
        return compare_scenes(args)
    from tmps import runtime
    from tmps.scene import load_scene

    l0 = args.l0 or load_scene(SCENES_DIR / f"{args.scene}.py", []).physics.l0
    with tempfile.TemporaryDirectory() as tmp:
        scratch = unpack_commit(args.base, Path(tmp))
        sys.path.insert(0, str(scratch))
        runtime.init("cpu")
        solvers = {"base": warmed_solver(BASE_PACKAGE, scratch / "scenes", args.scene, l0, scratch / "base_run"),
                   "this tree": warmed_solver("tmps", SCENES_DIR, args.scene, l0, scratch / "this_run")}
        compare(solvers, args, l0)
    return 0


def compare_scenes(args) -> int:
    """Two scenes of this tree as whole runs (probes on), taking turns chunk by chunk."""
    import taichi as ti

    from tmps import runtime
    from tmps.runner import Assembly
    from tmps.scene import load_scene
    from tmps.tools.scene_times import sets_for

    names = [n for n in args.scenes.split(",") if n]
    if len(names) != 2:
        raise SystemExit("paired: --scenes takes two scene names, FIRST,SECOND")
    runtime.init("cpu")
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            sets = sets_for(name, args.assignments)
            run = Assembly(load_scene(SCENES_DIR / f"{name}.py", sets), Path(tmp) / name, video=False)
            run.sim.t_end = args.warmup
            run.sim.run()
            runs[name] = run
        wall = {name: [] for name in names}
        for _ in range(args.chunks):
            for name, run in runs.items():
                solver, sim = run.solver, run.sim
                ti.sync()
                before, t0 = solver.fluid_particle_steps, time.perf_counter()
                sim.t_end = solver.time + args.steps * solver.dt
                sim.run()
                ti.sync()
                wall[name].append(1e9 * (time.perf_counter() - t0) / max(solver.fluid_particle_steps - before, 1))
        first, second = names
        print(f"{first} against {second}, each a whole run (probes on, no video), after {args.warmup:g} s; "
              f"{args.chunks} chunks of {args.steps} steps, taking turns; ns per fluid particle-step")
        print("| scene | fluid particles | wall min | wall median | simulated to [s] |")
        print("| --- | --- | --- | --- | --- |")
        for name, run in runs.items():
            print(f"| {name} | {run.solver.counts()['fluid']} | {min(wall[name]):.1f} | "
                  f"{statistics.median(wall[name]):.1f} | {run.solver.time:.2f} |")
        ratios = [b / a for a, b in zip(wall[first], wall[second])]
        print(f"{second} / {first}, wall time: median of the chunk ratios {statistics.median(ratios):.3f} "
              f"(quartiles {statistics.quantiles(ratios, n=4)[0]:.3f}-{statistics.quantiles(ratios, n=4)[2]:.3f})")
    return 0


def compare(solvers: dict, args, l0: float) -> None:
    import numpy as np
    import taichi as ti

    wall = {name: [] for name in solvers}
    cpu = {name: [] for name in solvers}
    for _ in range(args.chunks):
        for name, solver in solvers.items():
            ti.sync()
            before, t0, c0 = solver.fluid_particle_steps, time.perf_counter(), time.process_time()
            for _ in range(args.steps):
                solver.step()
            ti.sync()
            count = solver.fluid_particle_steps - before
            wall[name].append(1e9 * (time.perf_counter() - t0) / count)
            cpu[name].append(1e9 * (time.process_time() - c0) / count)
    print(f"{args.scene}, l0 = {l0:g} m, {args.chunks} chunks of {args.steps} steps, taking turns; "
          f"base = {args.base}; ns per fluid particle-step")
    print("| code | wall min | wall median | process min | process median |")
    print("| --- | --- | --- | --- | --- |")
    for name in solvers:
        print(f"| {name} | {min(wall[name]):.1f} | {statistics.median(wall[name]):.1f} | {min(cpu[name]):.1f} "
              f"| {statistics.median(cpu[name]):.1f} |")
    for label, times in (("wall", wall), ("process", cpu)):
        ratios = [new / old for old, new in zip(times["base"], times["this tree"])]
        print(f"this tree / base, {label} time: median of the chunk ratios {statistics.median(ratios):.3f}")
    a, b = (s.state.snapshot() for s in solvers.values())
    ia, ib = np.argsort(a["id"]), np.argsort(b["id"])  # the particles by id
    same = len(a["id"]) == len(b["id"]) and all(np.array_equal(a[k][ia], b[k][ib]) for k in ("x", "v", "p", "n", "kind"))
    print(f"same state after {solvers['base'].steps} steps: {'yes' if same else 'no'}")
    if not same and len(a["id"]) == len(b["id"]):  # a change of summation order: by how much, after these steps
        print("largest differences: " + ", ".join(f"{k} {np.abs(a[k][ia] - b[k][ib]).max():.3g} {unit}"
                                                   for k, unit in (("x", "m"), ("v", "m/s"))))


if __name__ == "__main__":
    raise SystemExit(main())
