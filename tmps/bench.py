"""Benchmark: the dam break at l0 = 2 mm (about 10,000 fluid particles), solver steps only.

    python -m tmps.bench [--arch cpu] [--fp64] [--l0 0.002] [--steps 300] [--warmup 50] [--repeats 3]

Prints ns per particle-step (per fluid particle), particle-steps per second and peak memory; the
figures are medians over the repeats.
"""
import argparse
import statistics
import time
from pathlib import Path

import taichi as ti

from tmps import runtime
from tmps.runtime import peak_rss_mib
from tmps.scene import SCENES_DIR


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--arch", choices=["cpu", "cuda", "vulkan"], default="cpu")
    ap.add_argument("--fp64", action="store_true")
    ap.add_argument("--scene", type=Path, default=SCENES_DIR / "dam_break.py")
    ap.add_argument("--l0", type=float, default=0.002)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)

    from tmps.scene import load_scene
    from tmps.solver import Solver

    scene = load_scene(args.scene, [f"l0={args.l0}"])
    runtime.init(args.arch, args.fp64)
    solver = Solver(scene)
    fluid = solver.counts()["fluid"]
    rss_before = peak_rss_mib()
    for _ in range(args.warmup):
        solver.step()
    ti.sync()
    times = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        for _ in range(args.steps):
            solver.step()
        ti.sync()
        times.append(time.perf_counter() - t0)
    median = statistics.median(times)
    ns = 1e9 * median / (args.steps * fluid)
    print(f"scene {scene.name}, l0 = {args.l0} m, {fluid} fluid particles ({len(scene.particles)} with walls), "
          f"arch {args.arch}, {'f64' if args.fp64 else 'f32'}, effects {sorted(str(e) for e in scene.effects)}")
    print(f"steps {args.steps} x {args.repeats} after {args.warmup} warm-up; times {', '.join(f'{t:.3f}' for t in times)} s")
    print(f"ns per particle-step        {ns:.1f}   (median of {args.repeats}, per fluid particle)")
    print(f"particle-steps per second   {1e9 / ns:.4g}")
    print(f"ms per step                 {1e3 * median / args.steps:.3f}")
    print(f"peak memory (RSS)           {peak_rss_mib():.0f} MiB (before stepping: {rss_before:.0f} MiB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
