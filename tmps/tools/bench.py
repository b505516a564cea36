"""Benchmark: the dam break at three particle spacings, each about 4 times the particles of the last.

    python -m tmps.tools.bench [--arch cpu] [--fp64] [--l0 0.002 0.001 0.0005] [--headline 0.002]
                         [--warmup-time 0.1] [--steps 200] [--repeats 3] [--profile]

Each size runs in a fresh process: the scene at that l0 with the time step scaled as the
accuracy-versus-cost study scales it (c dt / l0 = 0.3, the paper's acoustic Courant number), the
blow-up checks on (every run's diagnostics), no probes or video. It first runs ``--warmup-time``
simulated seconds, so that the timed steps see the collapsing column with its front running, not
water at rest; then ``--repeats`` times ``--steps`` steps. The figures are medians over the
repeats: ns per fluid particle-step (wall time over the live fluid particles of every step, summed),
particle-steps per second, ms per step and the process's peak memory. ``--profile`` adds, for the
headline size, the time of each kernel (Taichi's kernel profiler) and how often the neighbour lists
were rebuilt. The last line is ``ns_per_particle_step=N`` for the headline size.
"""
import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import time

from tmps.scene import SCENES_DIR

ACOUSTIC_COURANT = 0.3  # c dt / l0


def measure(args) -> dict:
    """One size, in this process: warm up, then time the repeats."""
    import taichi as ti

    from tmps import runtime
    from tmps.runner import Assembly
    from tmps.scene import load_scene
    import tempfile
    from dataclasses import replace

    probe_scene = load_scene(args.scene, [f"l0={args.l0}"])
    dt = ACOUSTIC_COURANT * args.l0 / probe_scene.physics.c
    scene = replace(load_scene(args.scene, [f"l0={args.l0}", f"dt={dt}"]), probes=())
    runtime.init(args.arch, args.fp64, **({"kernel_profiler": True} if args.profile else {}))
    with tempfile.TemporaryDirectory() as tmp:
        run = Assembly(scene, Path(tmp), video=False)
        sim, solver = run.sim, run.solver
        sim.t_end = args.warmup_time
        status = sim.run()
        ti.sync()
        if args.profile:
            ti.profiler.clear_kernel_profiler_info()
            stage_times = solver.time_stages()
        builds_before = solver.grid.builds
        times, particle_steps, steps = [], [], 0
        for _ in range(args.repeats):
            before, t0 = solver.fluid_particle_steps, time.perf_counter()
            sim.t_end = solver.time + args.steps * solver.dt
            status = sim.run()
            ti.sync()
            times.append(time.perf_counter() - t0)
            particle_steps.append(solver.fluid_particle_steps - before)
            steps += args.steps
        ns = [1e9 * t / n for t, n in zip(times, particle_steps)]
        out = {"l0_m": args.l0, "dt_s": dt, "status": status, "fluid": solver.counts()["fluid"],
               "particles": solver.counts()["live"], "times_s": times, "ns_per_particle_step": statistics.median(ns),
               "ms_per_step": 1e3 * statistics.median(times) / args.steps,
               "list_builds_per_100_steps": 100.0 * (solver.grid.builds - builds_before) / steps,
               "list_width": solver.grid.lists.width, "peak_memory_MiB": runtime.peak_rss_mib(),
               "arch": runtime.arch_name(), "precision": runtime.precision(),
               "effects": scene.effect_names}
        if args.profile:
            print(f"stages of the step at l0 = {args.l0} m (wall time, device synchronised around each):")
            print(stage_times.table(steps))
            print("kernels (Taichi's kernel profiler, one row per compiled task):")
            ti.profiler.print_kernel_profiler_info()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--arch", choices=["cpu", "cuda", "vulkan"], default="cpu")
    ap.add_argument("--fp64", action="store_true")
    ap.add_argument("--scene", type=Path, default=SCENES_DIR / "dam_break.py")
    ap.add_argument("--l0", type=float, nargs="+", default=[0.002, 0.001, 0.0005], help="particle spacings [m]")
    ap.add_argument("--headline", type=float, default=0.002, help="the spacing of the ns_per_particle_step line")
    ap.add_argument("--warmup-time", type=float, default=0.1, help="simulated seconds before timing")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--profile", action="store_true", help="kernel times for the headline size")
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)  # measure one size, print JSON
    args = ap.parse_args(argv)
    for name in ("steps", "repeats"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} {getattr(args, name)}: must be >= 1")
    if args.warmup_time < 0 or any(l0 <= 0 for l0 in args.l0):
        ap.error("--warmup-time must be >= 0 s and every --l0 > 0 m")
    if args.one:
        args.l0 = args.l0[0]
        print("BENCH " + json.dumps(measure(args)))
        return 0
    if args.headline not in args.l0:
        args.l0 = sorted(set(args.l0) | {args.headline}, reverse=True)
    rows = []
    for l0 in args.l0:
        cmd = [sys.executable, "-m", "tmps.tools.bench", "--one", "--arch", args.arch, "--scene", str(args.scene),
               "--l0", str(l0), "--warmup-time", str(args.warmup_time), "--steps", str(args.steps),
               "--repeats", str(args.repeats)] + (["--fp64"] if args.fp64 else []) + \
              (["--profile"] if args.profile and l0 == args.headline else [])
        done = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
        if done.returncode != 0:
            print(done.stdout + done.stderr, file=sys.stderr)
            return 1
        for line in done.stdout.splitlines():
            if line.startswith("BENCH "):
                rows.append(json.loads(line[6:]))
            elif args.profile and not line.startswith("[Taichi]"):
                print(line)
    first = rows[0]
    print(f"scene {args.scene.stem}, arch {first['arch']}, {first['precision']}, effects {first['effects']}, "
          f"c dt / l0 = {ACOUSTIC_COURANT}, timed after {args.warmup_time:g} s simulated, "
          f"{args.repeats} x {args.steps} steps, medians")
    print("| l0 [mm] | dt [s] | fluid particles | all particles | ns per particle-step | particle-steps per s "
          "| ms per step | list builds per 100 steps | peak memory [MiB] | status |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {1e3 * r['l0_m']:g} | {r['dt_s']:.3g} | {r['fluid']} | {r['particles']} | {r['ns_per_particle_step']:.1f} "
              f"| {1e9 / r['ns_per_particle_step']:.3g} | {r['ms_per_step']:.3f} | {r['list_builds_per_100_steps']:.1f} "
              f"| {r['peak_memory_MiB']:.0f} | {r['status']} |")
    ns = [r["ns_per_particle_step"] for r in rows]
    by_size = sorted(rows, key=lambda r: r["fluid"])
    print(f"largest / smallest ns per particle-step: {by_size[-1]['ns_per_particle_step'] / by_size[0]['ns_per_particle_step']:.2f}")
    headline = next(r for r in rows if r["l0_m"] == args.headline)
    print(f"ns_per_particle_step={headline['ns_per_particle_step']:.1f}")
    return 0 if all(r["status"] == "finished" for r in rows) and all(n > 0 for n in ns) else 1


if __name__ == "__main__":
    raise SystemExit(main())
