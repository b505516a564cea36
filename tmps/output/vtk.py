"""ParaView output: particle snapshots as VTK unstructured grids (.vtu) and a .pvd time series.

Written with meshio (a maintained reader and writer of VTK and many other mesh formats, which the
tests also use to read the files back), as vertex cells with point data: velocity (3 components,
z = 0, so that ParaView's Glyph filter takes it as a vector), pressure, number density, kind and
id. The water (FLUID and INFLOW) goes to ``OUT/vtk/particles_NNNNN.vtu`` every ``every`` simulated
seconds; the walls (WALL and DUMMY), which do not move, once to ``OUT/vtk/walls.vtu`` (again after
a structure was rebuilt, such as a moved weir crest). A scene's rigid bodies, which move, go with
each snapshot to ``OUT/vtk/bodies_NNNNN.vtu``, with the id of the body each particle belongs to
(``body``) beside the particle's own. ``OUT/particles.pvd`` lists the snapshots
with their times and the walls; ParaView opens it as one time series. Each file is written to a
temporary name and renamed, the .pvd after each snapshot. A checkpoint keeps the series, so that a
resumed run numbers its snapshots after those before.
"""
from pathlib import Path

import numpy as np

from tmps.output.files import atomic_path, write_text
from tmps.kinds import Kind


class VtkWriter:
    """A callback of the simulation loop, every ``every`` simulated seconds."""

    def __init__(self, out_dir: Path, every: float, bodies=None):
        self.out_dir = Path(out_dir)
        self.bodies = bodies  # the scene's RigidBodies record, or None
        self.folder = self.out_dir / "vtk"
        self.every = every
        self.entries = []  # (time, file name)
        self.walls_key = None

    def state(self) -> dict:
        """What a checkpoint keeps, so that a resumed run continues the series."""
        return {"entries": list(self.entries), "walls_key": self.walls_key}

    def restore(self, state: dict) -> None:
        self.entries = list(state["entries"])
        # the walls again if this folder lacks them (a resume into another --out)
        self.walls_key = state["walls_key"] if (self.folder / "walls.vtu").exists() else None

    @property
    def files(self) -> list:
        return ["particles.pvd"] if self.entries else []

    def initialize(self, sim) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)

    def __call__(self, sim) -> None:
        snap = sim.snapshot()
        kind = snap["kind"]
        water = (kind == Kind.FLUID) | (kind == Kind.INFLOW)
        walls = (kind == Kind.WALL) | (kind == Kind.DUMMY)
        if self.bodies is not None:
            lo, hi = self.bodies.particle_ids()
            body = (snap["id"] >= lo) & (snap["id"] < hi)
            walls &= ~body
        key = (int(walls.sum()), float(snap["x"][walls, 1].max()) if walls.any() else 0.0)
        if key != self.walls_key:  # first snapshot, or a structure was rebuilt
            self.write(self.folder / "walls.vtu", snap, walls)
            self.walls_key = key
        name = f"particles_{len(self.entries):05d}.vtu"
        self.write(self.folder / name, snap, water)
        if self.bodies is not None:
            owner = self.bodies.owners()
            self.write(self.folder / f"bodies_{len(self.entries):05d}.vtu", snap, body,
                       extra={"body": owner[snap["id"][body] - lo].astype(np.int32)})
        self.entries.append((sim.solver.time, name))
        self.write_pvd()

    @staticmethod
    def write(path: Path, snap: dict, keep, extra=None) -> None:
        import meshio

        n = int(np.count_nonzero(keep))
        points = np.zeros((n, 3), np.float64)
        points[:, :2] = snap["x"][keep]
        velocity = np.zeros((n, 3), np.float64)
        velocity[:, :2] = snap["v"][keep]
        mesh = meshio.Mesh(points, [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
                           point_data={"velocity": velocity, "pressure": snap["p"][keep].astype(np.float64),
                                       "number_density": snap["n"][keep].astype(np.float64),
                                       "kind": snap["kind"][keep].astype(np.int32), "id": snap["id"][keep].astype(np.int32),
                                       **(extra or {})})
        with atomic_path(path) as tmp:
            meshio.write(tmp, mesh, file_format="vtu")

    def write_pvd(self) -> None:
        lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "  <Collection>"]
        lines += [f'    <DataSet timestep="{t:.6f}" part="0" file="vtk/{name}"/>' for t, name in self.entries]
        if self.bodies is not None:
            lines += [f'    <DataSet timestep="{t:.6f}" part="2" file="vtk/{name.replace("particles_", "bodies_")}"/>'
                      for t, name in self.entries]
        lines += ['    <DataSet timestep="0" part="1" file="vtk/walls.vtu"/>', "  </Collection>", "</VTKFile>"]
        write_text(self.out_dir / "particles.pvd", "\n".join(lines) + "\n")

    def finish(self, sim) -> dict:
        return {"vtk_snapshots": len(self.entries), "vtk_series": "particles.pvd" if self.entries else None}
