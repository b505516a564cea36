"""The probe: a measurement taken from particle snapshots on a schedule of simulated time.

Each probe derives from ``Probe``: ``interval`` (simulated seconds between samples),
``sample(sim, snapshot)`` and ``write(out_dir) -> dict``, which writes the probe's files and returns
its figures for the summary. ``sim`` is the running Simulation (its solver's time, ledger, ...);
``snapshot`` a host copy of the live particles. The simulation loop drives a probe as a callback
(``Probe.__call__`` on its schedule, ``finish`` after the last step).
"""
from importlib import resources
from pathlib import Path

import numpy as np


def load_reference(name: str) -> np.ndarray:
    """A reference table shipped in tmps/data (comment lines start with #; the first row is a header)."""
    text = resources.files("tmps").joinpath("data", name).read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    return np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


class Probe:
    """A measurement as a callback of the simulation loop: sampled on its schedule from the
    snapshot the callbacks of a step share, its files written into the run's folder at the end."""

    interval = 0.01  # simulated seconds between samples

    def __call__(self, sim) -> None:
        self.sample(sim, sim.snapshot())

    def sample(self, sim, snap) -> None:
        raise NotImplementedError

    def finish(self, sim) -> dict:
        return self.write(Path(sim.out_dir))

    def write(self, out_dir: Path) -> dict:
        return {}
