"""Particle layouts on the square lattice: fluid blocks, and walls with dummy layers behind them.

Lattice nodes sit at ((i + 1/2) l0, (j + 1/2) l0), so a wall surface placed on a multiple of l0 lies
half a spacing from the first fluid and the first wall particle. Solids are given as boxes; of a
solid's nodes only the layer next to open space becomes WALL particles and the next
``dummy_layers`` layers become DUMMY particles (paper §3.1). Deeper nodes are dropped.
"""
from dataclasses import dataclass
import math

import numpy as np

from tmps.errors import require
from tmps.kinds import Kind


@dataclass(frozen=True)
class Box:
    """Axis-aligned rectangle [x0, x1] x [y0, y1] in metres."""

    x0: float
    y0: float
    x1: float
    y1: float

    def __post_init__(self):
        require(self.x1 > self.x0 and self.y1 > self.y0, "box", self, "needs x1 > x0 and y1 > y0")

    def contains(self, xy: np.ndarray) -> np.ndarray:
        x, y = xy[..., 0], xy[..., 1]
        return (x > self.x0) & (x < self.x1) & (y > self.y0) & (y < self.y1)

    def grown(self, margin: float) -> "Box":
        return Box(self.x0 - margin, self.y0 - margin, self.x1 + margin, self.y1 + margin)

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0


@dataclass(frozen=True)
class ParticleSet:
    """Initial particles: positions (N, 2) in m, velocities (N, 2) in m/s, kinds (N,)."""

    positions: np.ndarray
    velocities: np.ndarray
    kinds: np.ndarray

    def count(self, kind: Kind) -> int:
        return int(np.count_nonzero(self.kinds == kind))

    def __len__(self) -> int:
        return len(self.kinds)


def open_tank(width: float, wall_height: float, thickness: float) -> list:
    """The solids of a tank open at the top: its floor (top at y = 0, from x = 0 to ``width``) and
    its two side walls up to ``wall_height``, each ``thickness`` thick (a wall layer and its dummies)."""
    t = thickness
    return [Box(-t, -t, width + t, 0.0), Box(-t, -t, 0.0, wall_height), Box(width, -t, width + t, wall_height)]


def dummy_layers_for(re_over_l0: float) -> int:
    """Dummy layers behind the wall layer so that a wall particle's number density is complete."""
    return max(2, int(math.floor(re_over_l0)))


def chebyshev_depth(solid: np.ndarray, layers: int = None, open_edges: bool = False) -> np.ndarray:
    """Each node's Chebyshev layer in the boolean grid ``solid``: 1 for the solid nodes next to open
    space (the nodes not in ``solid``, and beyond the grid's edges where ``open_edges``), 2 for those
    behind them, ..., up to ``layers`` (None: every solid node); 0 for the solid nodes deeper than
    that, -1 for the open nodes."""
    depth = np.where(solid, 0, -1)
    reached = ~solid
    layer = 0
    while (layers is None or layer < layers) and (depth == 0).any():
        layer += 1
        padded = np.pad(reached, 1, constant_values=open_edges)
        near = np.zeros_like(reached)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                near |= padded[1 + di:padded.shape[0] - 1 + di, 1 + dj:padded.shape[1] - 1 + dj]
        new = near & solid & (depth == 0)
        if not new.any():  # solid enclosed by closed edges: no deeper layer is reached
            break
        depth[new] = layer
        reached |= new
    return depth


def first_inside(solids, xy: np.ndarray, which: np.ndarray, margin: float):
    """The first solid box with a particle of ``which`` more than ``margin`` inside it, and those
    particles' indices; None if there is none. A box no thicker than 2 margin holds none."""
    for box in solids:
        if box.width > 2 * margin and box.height > 2 * margin:
            inside = which & box.grown(-margin).contains(xy)
            if inside.any():
                return box, np.flatnonzero(inside)
    return None


MAX_LATTICE_NODES = 20_000_000  # a scene's lattice (its particles and the empty nodes among them), ~1 GB to build


def lattice_particles(l0: float, re_over_l0: float, bounds: Box, fluid: list, solids: list,
                      fluid_velocity=(0.0, 0.0), hollows=()) -> ParticleSet:
    """Fill ``fluid`` boxes with FLUID particles and line ``solids`` with WALL and DUMMY particles.

    ``bounds`` limits where any particle is placed (it should hold the walls and their dummies).
    A fluid node inside a solid stays solid. ``hollows`` are solid for the layering but get no
    particles: room for a structure built separately (e.g. a weir plate that moves).
    """
    layers = 1 + dummy_layers_for(re_over_l0)
    i0, i1 = math.floor(bounds.x0 / l0), math.ceil(bounds.x1 / l0)
    j0, j1 = math.floor(bounds.y0 / l0), math.ceil(bounds.y1 / l0)
    nodes = (i1 - i0) * (j1 - j0)
    require(nodes <= MAX_LATTICE_NODES, "l0", l0,
            f"the scene's {bounds.width:g} x {bounds.height:g} m at this spacing is a lattice of {nodes:.3g} nodes; at most "
            f"{MAX_LATTICE_NODES:.0e} (l0 >= {math.sqrt(bounds.width * bounds.height / MAX_LATTICE_NODES):.2g} m)")
    gx, gy = np.meshgrid((np.arange(i0, i1) + 0.5) * l0, (np.arange(j0, j1) + 0.5) * l0, indexing="ij")
    nodes = np.stack([gx, gy], axis=-1)
    solid = np.zeros(gx.shape, bool)
    for box in list(solids) + list(hollows):
        solid |= box.contains(nodes)
    hollow = np.zeros(gx.shape, bool)
    for box in hollows:
        hollow |= box.contains(nodes)
    is_fluid = np.zeros(gx.shape, bool)
    for box in fluid:
        is_fluid |= box.contains(nodes)
    is_fluid &= ~solid

    depth = chebyshev_depth(solid, layers)

    kinds = np.full(gx.shape, -1, np.int32)
    kinds[is_fluid] = Kind.FLUID
    kinds[depth == 1] = Kind.WALL
    kinds[(depth >= 2) & (depth <= layers)] = Kind.DUMMY
    kinds[hollow] = -1
    keep = kinds >= 0
    positions = nodes[keep]
    kinds = kinds[keep]
    velocities = np.zeros_like(positions)
    velocities[kinds == Kind.FLUID] = fluid_velocity
    return ParticleSet(positions, velocities, kinds)
