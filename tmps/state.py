"""Particle state in Taichi fields of fixed capacity with a live count."""
import numpy as np
import taichi as ti

from tmps.geometry import ParticleSet
from tmps.runtime import serialize_light_loops


@ti.data_oriented
class ParticleState:
    """Position x, velocity v, pressure p, number density n, kind and a stable id per particle.

    Live particles occupy slots [0, n_live); binning reorders them by cell (see neighbours.py).
    ``scratch`` has the same layout and only serves that reordering.
    """

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        record = ti.types.struct(x=ti.math.vec2, v=ti.math.vec2, p=float, n=float, kind=ti.i32, id=ti.i32)
        self.particles = record.field(shape=self.capacity, layout=ti.Layout.SOA)
        self.scratch = record.field(shape=self.capacity, layout=ti.Layout.SOA)
        self.n_live = ti.field(ti.i32, shape=())
        self.real = ti.lang.impl.current_cfg().default_fp
        self.numpy_real = np.float64 if self.real == ti.f64 else np.float32  # the host's twin of ``real``
        self.serial = serialize_light_loops()  # the copy to the host is an O(1)-per-particle loop

    def load(self, particles: ParticleSet) -> None:
        n = len(particles)
        if n > self.capacity:
            raise ValueError(f"{n} particles exceed the capacity {self.capacity}")
        pad = self.capacity - n
        real = self.numpy_real
        self.particles.from_numpy({
            "x": np.pad(particles.positions, ((0, pad), (0, 0))).astype(real),
            "v": np.pad(particles.velocities, ((0, pad), (0, 0))).astype(real),
            "p": np.zeros(self.capacity, real),
            "n": np.zeros(self.capacity, real),
            "kind": np.pad(particles.kinds.astype(np.int32), (0, pad), constant_values=-1),
            "id": np.arange(self.capacity, dtype=np.int32),
        })
        self.n_live[None] = n

    @ti.kernel
    def _export(self, x: ti.types.ndarray(), v: ti.types.ndarray(), p: ti.types.ndarray(), n: ti.types.ndarray(),
                kind: ti.types.ndarray(), pid: ti.types.ndarray()):
        ti.loop_config(serialize=self.serial)
        for i in range(x.shape[0]):
            for d in ti.static(range(2)):
                x[i, d] = self.particles[i].x[d]
                v[i, d] = self.particles[i].v[d]
            p[i], n[i] = self.particles[i].p, self.particles[i].n
            kind[i], pid[i] = self.particles[i].kind, self.particles[i].id

    def snapshot(self, vacant: bool = False) -> dict:
        """Host copies of the live particles' arrays, keyed by member name (one kernel launch);
        with ``vacant`` the slots of removed particles that wait for the next binning too, in slot order."""
        count = self.n_live[None]
        real = self.numpy_real
        arrays = {"x": np.empty((count, 2), real), "v": np.empty((count, 2), real), "p": np.empty(count, real),
                  "n": np.empty(count, real), "kind": np.empty(count, np.int32), "id": np.empty(count, np.int32)}
        if count:
            self._export(*arrays.values())
        if vacant:
            return arrays
        keep = arrays["kind"] >= 0
        return arrays if keep.all() else {name: array[keep] for name, array in arrays.items()}


class DeviceCount:
    """A count that kernels add to on the device (``device[None] += k``) and the host reads rarely:
    ``step()`` after each step adds the device's i32 into the host's integer every ``every`` steps,
    long before the i32 could overflow; ``total`` drains and reads it."""

    def __init__(self, every: int = 100):
        self.device = ti.field(ti.i32, shape=())
        self.every, self.host, self.undrained = int(every), 0, 0

    def step(self) -> None:
        self.undrained += 1
        if self.undrained >= self.every:
            self.drain()

    def drain(self) -> None:
        self.host += int(self.device[None])
        self.device[None] = 0
        self.undrained = 0

    @property
    def total(self) -> int:
        self.drain()
        return self.host

    def reset(self, total: int) -> None:
        """Start again from ``total`` (a resumed run's count)."""
        self.host, self.undrained = int(total), 0
        self.device[None] = 0
