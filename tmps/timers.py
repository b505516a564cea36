"""Stage timers (as warp's ScopedTimer): the wall time of each stage of the step, for
``python -m tmps.tools.bench --profile``. Off by default: a solver's stages are then its kernels as they are."""
from collections import defaultdict
import time

import taichi as ti


class StageTimes:
    def __init__(self):
        self.seconds = defaultdict(float)
        self.calls = defaultdict(int)

    def wrap(self, name: str, stage):
        """``stage``, timed under ``name`` (synchronising the device before and after)."""

        def timed(*args):
            ti.sync()
            start = time.perf_counter()
            out = stage(*args)
            ti.sync()
            self.seconds[name] += time.perf_counter() - start
            self.calls[name] += 1
            return out

        return timed

    def table(self, steps: int) -> str:
        total = sum(self.seconds.values())
        rows = ["| stage | calls | ms per step | share |", "| --- | --- | --- | --- |"]
        for name, seconds in sorted(self.seconds.items(), key=lambda kv: -kv[1]):
            rows.append(f"| {name} | {self.calls[name]} | {1e3 * seconds / steps:.3f} | {100 * seconds / total:.1f}% |")
        return "\n".join(rows)
