"""The shapes of rigid bodies: rectangles and discs on the lattice, with their nodes, corners,
outlines and the overlap test between two shapes. Numpy only (no Taichi): placement
(tmps/effects/bodies.py), contact (tmps/contact.py), the bodies' log and the figures use them.
"""
from dataclasses import dataclass
import math

import numpy as np

from tmps.errors import require
from tmps.geometry import chebyshev_depth

RECTANGLE, DISC = 0, 1  # a shape's code in the contact kernels
SHAPES = ("rectangle", "disc")


@dataclass(frozen=True)
class Body:
    """A rigid body: a rectangle (``width`` x ``height``) or a disc (``radius``), of ``density``,
    centred at (x, y) and turned by ``angle`` (radians, anticlockwise)."""

    shape: str
    density: float  # [kg/m^3]
    x: float  # centre [m]
    y: float
    width: float = 0.0  # rectangle [m]
    height: float = 0.0
    radius: float = 0.0  # disc [m]
    angle: float = 0.0  # [rad]
    u: float = 0.0  # initial velocity [m/s]
    v: float = 0.0
    omega: float = 0.0  # initial angular velocity [rad/s]

    def check(self, l0: float, name: str = "body") -> None:
        require(self.shape in SHAPES, f"{name} shape", self.shape, "must be rectangle or disc")
        require(math.isfinite(self.density) and self.density > 0, f"{name} density", self.density,
                "must be > 0 kg/m^3")
        for label, value in (("x", self.x), ("y", self.y), ("angle", self.angle), ("u", self.u), ("v", self.v),
                             ("omega", self.omega)):
            require(math.isfinite(value), f"{name} {label}", value, "must be a finite number")
        if self.shape == "rectangle":
            for label, size in (("width", self.width), ("height", self.height)):
                require(math.isfinite(size) and size >= 2 * l0 - 1e-12, f"{name} {label}", size,
                        f"must be at least 2 l0 = {2 * l0:g} m")
                cells = size / l0
                require(abs(cells - round(cells)) < 1e-6, f"{name} {label}", size,
                        f"must be a whole number of particle spacings (l0 = {l0:g} m)")
        else:
            require(math.isfinite(self.radius) and self.radius >= l0 - 1e-12, f"{name} radius", self.radius,
                    f"must be at least l0 = {l0:g} m (a disc at least 2 l0 across)")

    @property
    def half(self) -> tuple:
        """Half sizes of the shape's bounding box in the body's frame [m]."""
        return (0.5 * self.width, 0.5 * self.height) if self.shape == "rectangle" else (self.radius, self.radius)

    def nodes(self, l0: float):
        """The lattice nodes of the shape in the body's frame, and each node's Chebyshev depth from
        the outside (1 on the outer layer)."""
        if self.shape == "rectangle":
            cols, rows = int(round(self.width / l0)), int(round(self.height / l0))
            i, j = np.meshgrid(np.arange(cols), np.arange(rows), indexing="ij")
            offsets = np.stack([(i + 0.5) * l0 - 0.5 * cols * l0, (j + 0.5) * l0 - 0.5 * rows * l0], -1)
            depth = np.minimum(np.minimum(i + 1, cols - i), np.minimum(j + 1, rows - j))
            return offsets.reshape(-1, 2), depth.ravel()
        n = int(math.ceil(self.radius / l0))
        i, j = np.meshgrid(np.arange(-n, n), np.arange(-n, n), indexing="ij")
        centres = np.stack([(i + 0.5) * l0, (j + 0.5) * l0], -1)
        inside = np.hypot(centres[..., 0], centres[..., 1]) < self.radius
        depth = chebyshev_depth(inside, open_edges=True)  # the grid is the disc's bounding box
        return centres[inside], depth[inside]

    @property
    def size(self) -> float:
        """The body's least extent: a rectangle's shorter side, a disc's diameter [m]."""
        return min(self.width, self.height) if self.shape == "rectangle" else 2.0 * self.radius

    def rotation(self) -> np.ndarray:
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    def corners(self) -> np.ndarray:
        hx, hy = self.half
        return np.array([self.x, self.y]) + np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) @ self.rotation().T

    def contains(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Points strictly inside the shape grown by ``margin``."""
        local = (np.asarray(points, float) - [self.x, self.y]) @ self.rotation()
        if self.shape == "disc":
            return np.hypot(local[:, 0], local[:, 1]) < self.radius + margin
        hx, hy = self.half
        return (np.abs(local[:, 0]) < hx + margin) & (np.abs(local[:, 1]) < hy + margin)


def overlap(a: Body, b: Body, tolerance: float) -> bool:
    """True if the two shapes overlap by more than ``tolerance`` (touching is allowed)."""
    if a.shape == "disc" and b.shape == "disc":
        return math.hypot(a.x - b.x, a.y - b.y) < a.radius + b.radius - tolerance
    if a.shape == "disc" or b.shape == "disc":
        disc, rect = (a, b) if a.shape == "disc" else (b, a)
        local = (np.array([disc.x, disc.y]) - [rect.x, rect.y]) @ rect.rotation()
        hx, hy = rect.half
        nearest = np.clip(local, [-hx, -hy], [hx, hy])
        inside = abs(local[0]) < hx and abs(local[1]) < hy
        return inside or float(np.hypot(*(local - nearest))) < disc.radius - tolerance
    for first, second in ((a, b), (b, a)):  # separating axes: the edges' normals of both rectangles
        for axis in first.rotation().T:
            pa, pb = first.corners() @ axis, second.corners() @ axis
            if pa.max() <= pb.min() + tolerance or pb.max() <= pa.min() + tolerance:
                return False
    return True


def box_body(box) -> Body:
    """A fixed solid (tmps.geometry.Box) as a rectangle, for the contact tests."""
    return Body("rectangle", 1.0, 0.5 * (box.x0 + box.x1), 0.5 * (box.y0 + box.y1), box.width, box.height)


def outline(body: Body, points: int = 24) -> np.ndarray:
    """The shape's outline [m]: a rectangle's four corners, a disc's ``points`` points on its rim."""
    if body.shape == "rectangle":
        return body.corners()
    a = np.linspace(0, 2 * np.pi, points, endpoint=False)
    return np.stack([body.x + body.radius * np.cos(a), body.y + body.radius * np.sin(a)], -1)
