"""Checkpoints: the full state of a run in one ``.npz`` file, written atomically.

A checkpoint holds the solver's state (``Solver.give_state``: particles in slot order, the
neighbour lists and the positions they were built at, counters, the effects' state), the scene's
name and parameters, the precision, and the pickled state of the run's callbacks (probe
accumulators, schedules, diagnostics), so that a resumed run continues exactly where the first one
stopped (``Solver.take_state``).

The file's arrays: ``particle_<name>`` per particle field, ``list_x_ref``, ``list_count`` and
``list_index`` (the neighbour lists, when they hold), ``scalars`` (the solver's counters in the
order of COUNTERS), ``effect_<effect>_<key>`` per effect's state, and the meta data of REQUIRED.
"""
import io
import json
from dataclasses import asdict
from pathlib import Path
import pickle
import zipfile

import numpy as np

from tmps.errors import InputError
from tmps.output.files import write_npz
from tmps.solver import SolverState

FORMAT = "tmps-checkpoint-4"  # 4: the flume's observation kept as summed pieces and their verdicts
REQUIRED = ("format", "scene", "params", "precision", "callbacks", "scalars", "particle_x", "particle_v", "particle_p",
            "particle_n", "particle_kind", "particle_id")
COUNTERS = ("time", "steps", "n_created", "next_id", "n_removed", "n_left", "n_nonfinite", "move", "dt",
            "fluid_particle_steps")
LISTS = ("x_ref", "count", "index")


def arrays_of(state: SolverState) -> dict:
    """The file's arrays of a solver's state."""
    out = {f"particle_{name}": array for name, array in state.particles.items()}
    if state.lists is not None:
        out.update({f"list_{key}": state.lists[key] for key in LISTS})
    out["scalars"] = np.array([state.counters[k] for k in COUNTERS], np.float64)
    for effect, values in state.effects.items():
        out.update({f"effect_{effect}_{key}": value for key, value in values.items()})
    return out


def state_of(data: dict, effect_names) -> SolverState:
    """The solver's state from the file's arrays (``arrays_of``'s inverse)."""
    particles = {key[len("particle_"):]: value for key, value in data.items() if key.startswith("particle_")}
    lists = {key: data[f"list_{key}"] for key in LISTS} if "list_index" in data else None
    effects = {}
    for name in effect_names:
        prefix = f"effect_{name}_"
        effects[name] = {key[len(prefix):]: value for key, value in data.items() if key.startswith(prefix)}
    return SolverState(particles=particles, lists=lists, counters=dict(zip(COUNTERS, data["scalars"])), effects=effects)


def save(path: Path, scene, precision: str, solver_state: SolverState, callbacks) -> None:
    """Write to a temporary file, then rename: an interrupted write never damages the last checkpoint."""
    path = Path(path)
    meta = {"format": np.array(FORMAT), "scene": np.array(scene.name),
            "params": np.array(json.dumps(asdict(scene.params), sort_keys=True)), "precision": np.array(precision),
            "callbacks": np.frombuffer(pickle.dumps(callbacks), np.uint8)}
    write_npz(path, **meta, **arrays_of(solver_state))


def load(path: Path, scene, precision: str):
    """Read and check a checkpoint against the scene and precision of this run.

    Returns (solver_state, callbacks): a SolverState for ``Solver.take_state`` and the callbacks'
    state. A missing, damaged or mismatched file is an InputError."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"--resume {str(path)!r}: no such checkpoint file")
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {key: npz[key] for key in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"--resume {str(path)!r}: the checkpoint is damaged ({type(exc).__name__}: {exc})") from exc
    missing = [key for key in REQUIRED if key not in data]
    if missing or str(data.get("format", "")) != FORMAT:
        raise InputError(f"--resume {str(path)!r}: not a {FORMAT} file (missing {', '.join(missing) or 'format'})")
    if str(data["scene"]) != scene.name:
        raise InputError(f"--resume {str(path)!r}: written by scene {str(data['scene'])!r}, not {scene.name!r}")
    params = json.loads(str(data["params"]))
    ours = json.loads(json.dumps(asdict(scene.params), sort_keys=True))
    differ = sorted(k for k in set(params) | set(ours) if params.get(k) != ours.get(k) and k != "t_end")
    if differ:
        raise InputError(f"--resume {str(path)!r}: the checkpoint's parameters differ from this run's in "
                         + ", ".join(f"{k} ({params.get(k)!r} there, {ours.get(k)!r} here)" for k in differ))
    if str(data["precision"]) != precision:
        raise InputError(f"--resume {str(path)!r}: written in {data['precision']}, this run is {precision}")
    try:
        callbacks = pickle.load(io.BytesIO(data.pop("callbacks").tobytes()))
    except Exception as exc:  # a truncated or foreign pickle
        raise InputError(f"--resume {str(path)!r}: the checkpoint is damaged (callbacks: {exc})") from exc
    return state_of(data, scene.effect_names), callbacks


class Checkpoints:
    """A callback of the simulation loop: ``checkpoint.npz`` every ``every`` simulated seconds (None:
    never) and at the end of a run that ended cleanly (finished, or stopped by a signal after a
    step), unless it holds that step already; not at the end of a run cut mid-step, stopped by a
    check or whose outputs failed: its last checkpoint stays. After a blow-up, the state of the
    last check that passed as ``last_good.npz``. ``callbacks()`` gives the state of the run's
    callbacks to keep beside the solver's."""

    def __init__(self, out_dir: Path, scene, precision: str, every: float, callbacks, diagnostics):
        self.out_dir, self.scene, self.precision, self.every = Path(out_dir), scene, precision, every
        self.callbacks, self.diagnostics = callbacks, diagnostics
        self.saved_step = None  # the step of the last checkpoint.npz this run wrote

    def save(self, sim, name: str = "checkpoint.npz", state: SolverState = None) -> None:
        save(self.out_dir / name, self.scene, self.precision, state or sim.solver.give_state(), self.callbacks())
        if name == "checkpoint.npz":
            self.saved_step = sim.solver.steps

    def __call__(self, sim) -> None:
        if sim.solver.steps:
            self.save(sim)

    @property
    def files(self) -> list:
        return [name for name in ("checkpoint.npz", "last_good.npz") if (self.out_dir / name).exists()]

    def finish(self, sim) -> dict:
        if sim.status.startswith("stopped: blow-up") and self.diagnostics.last_good is not None:
            self.save(sim, "last_good.npz", self.diagnostics.last_good)
        elif (self.every and sim.clean_stop and not sim.status.startswith("failed")
              and self.saved_step != sim.solver.steps):
            self.save(sim)
        return {}
