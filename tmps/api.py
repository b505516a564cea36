"""The Python API: load a scene, change it, run it, and get its results as numpy arrays.

    import tmps
    run = tmps.run("plunging", h_out=0.12, t_end=5, video=False)   # a packaged scene, or a scene file's path
    run.summary["probes"]["h_out_m"]       # summary.json as a dict
    run.particles["x"], run.particles["v"]  # the final particles (no vacant slots)
    run.table("profile.csv")                # any CSV the run wrote, as a numpy record array

    scene = tmps.load("undular", h_init=0.19)   # a Scene: frozen, but dataclasses.replace works
    run = tmps.run(scene, out="renders/mine")

``python -m tmps`` is a thin layer over the same ``run_scene``. Taichi is initialised by each
``run`` (``ti.init`` resets the runtime, so every run allocates its fields in a fresh runtime, with
its own arch and precision, and nothing of the run before stays allocated): several runs in one
notebook or script work one after the other, each with its results copied to numpy first. Arrays
of Taichi fields from an earlier run are not valid after the next one starts.
"""
from dataclasses import dataclass
import json
from pathlib import Path
import tempfile

import numpy as np

from tmps.errors import InputError
from tmps.scene import Scene, load_scene


def load(scene_file, assignments=(), **params) -> Scene:
    """The scene of ``scene_file`` with parameters changed: ``name=value`` strings as on the command
    line, or typed keywords (``h_out=0.12``). Bad input raises InputError naming the parameter."""
    return load_scene(scene_file, list(assignments), **params)


@dataclass
class RunResult:
    summary: dict  # summary.json
    out_dir: Path  # where the run's files are
    particles: dict  # the final live particles: x, v, p, n, kind, id as numpy arrays

    @property
    def probes(self) -> dict:
        return self.summary["probes"]

    @property
    def status(self) -> str:
        return self.summary["status"]

    def table(self, name: str) -> np.ndarray:
        """A CSV the run wrote (e.g. "profile.csv", "front.csv") as a numpy record array."""
        path = self.out_dir / name
        if not path.exists():
            raise InputError(f"table {name!r}: the run wrote no such file; it has "
                             f"{', '.join(sorted(p.name for p in self.out_dir.glob('*.csv')))}")
        return np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")


def run(scene, out=None, video: bool = False, arch: str = "cpu", fp64: bool = False, checkpoint_every: float = None,
        vtk_every: float = None, assignments=(), **params) -> RunResult:
    """Run ``scene`` (a Scene, or a scene file with ``assignments`` / ``params`` applied) to its
    t_end and return its results. ``out``: the output folder (default: a new temporary folder)."""
    if not isinstance(scene, Scene):
        scene = load(scene, assignments, **params)
    elif params or assignments:
        raise InputError("params: change a loaded Scene with tmps.load(...) or dataclasses.replace, not run(scene, ...)")
    for name, value in (("checkpoint_every", checkpoint_every), ("vtk_every", vtk_every)):
        if value is not None and not value > 0:
            raise InputError(f"{name} = {value!r}: must be > 0 s")
    from tmps import runtime
    from tmps.runner import run_scene

    runtime.init(arch, fp64)
    out_dir = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix=f"tmps_{scene.name}_"))
    holder = {}
    summary = run_scene(scene, out_dir, video=video, checkpoint_every=checkpoint_every, vtk_every=vtk_every,
                        on_finish=lambda solver: holder.update(particles=solver.state.snapshot()))
    return RunResult(summary=json.loads(json.dumps(summary, default=str)), out_dir=out_dir,
                     particles={k: np.array(v) for k, v in holder["particles"].items()})
