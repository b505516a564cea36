"""Headless rendering: a Taichi kernel draws particles coloured by speed into an image field;
the frames stream into an H.264 MP4 as the run goes (``tmps.output.video``). No window or display is used.

Colour map: viridis (perceptually uniform), 17 samples of matplotlib's table, linearly interpolated.
"""

import numpy as np
import taichi as ti
from PIL import Image, ImageDraw, ImageFont

from tmps.kinds import Kind

VIRIDIS = (
    (0.2670, 0.0049, 0.3294), (0.2823, 0.0950, 0.4173), (0.2788, 0.1755, 0.4834), (0.2590, 0.2515, 0.5247),
    (0.2297, 0.3224, 0.5457), (0.1994, 0.3876, 0.5546), (0.1727, 0.4488, 0.5579), (0.1490, 0.5081, 0.5572),
    (0.1276, 0.5669, 0.5506), (0.1206, 0.6258, 0.5335), (0.1579, 0.6838, 0.5017), (0.2461, 0.7389, 0.4520),
    (0.3692, 0.7889, 0.3829), (0.5160, 0.8312, 0.2943), (0.6785, 0.8637, 0.1895), (0.8456, 0.8873, 0.0997),
    (0.9932, 0.9062, 0.1439),
)
N_COLOURS = len(VIRIDIS)
BACKGROUND = (1.0, 1.0, 1.0)
WALL_GREY = (0.55, 0.55, 0.55)
BODY_RED = (0.72, 0.25, 0.18)  # the bodies' particles (tmps/effects/bodies.py)
LEGEND_HEIGHT = 48
FLUID, WALL, DUMMY, INFLOW = int(Kind.FLUID), int(Kind.WALL), int(Kind.DUMMY), int(Kind.INFLOW)


def colormap_host(s: np.ndarray) -> np.ndarray:
    """Viridis at s in [0, 1] (clipped), as RGB floats; the host twin of the kernel's lookup."""
    table = np.array(VIRIDIS)
    u = np.clip(s, 0.0, 1.0) * (len(table) - 1)
    k = np.minimum(np.floor(u).astype(int), len(table) - 2)
    f = (u - k)[..., None]
    return table[k] * (1 - f) + table[k + 1] * f


def _round16(n: float) -> int:
    return max(16, int(round(n / 16.0)) * 16)


def frame_size(view, width: int):
    """Image size (width, height of the flow view) in pixels, multiples of 16 for H.264."""
    w = _round16(width)
    return w, _round16(w * view.height / view.width)


def _font(size: int):
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has only the small bitmap font
        return ImageFont.load_default()


@ti.data_oriented
class Renderer:
    """Draws the particles of ``state`` into ``image`` (rows top-down) over the box ``view``."""

    def __init__(self, view, width: int, l0: float, speed_max: float, bodies=(0, 0)):
        self.view = view
        self.bodies = tuple(int(i) for i in bodies)  # the bodies' particle ids [first, end), drawn in their colour
        self.width, self.view_height = frame_size(view, width)
        self.height = self.view_height + LEGEND_HEIGHT
        self.scale = self.width / view.width  # px per m
        self.radius = max(1.0, 0.5 * l0 * self.scale)
        self.speed_max = float(speed_max)
        self.image = ti.Vector.field(3, ti.u8, shape=(self.view_height, self.width))  # no kernel runs here
        self.legend = self._legend_strip()

    @ti.func
    def colormap(self, s):
        table = ti.Matrix(VIRIDIS)  # compile-time constant
        u = ti.min(ti.max(s, 0.0), 1.0) * (N_COLOURS - 1)
        k = ti.min(ti.cast(ti.floor(u), ti.i32), N_COLOURS - 2)
        f = u - k
        return ti.math.vec3(table[k, 0], table[k, 1], table[k, 2]) * (1.0 - f) + \
            ti.math.vec3(table[k + 1, 0], table[k + 1, 1], table[k + 1, 2]) * f

    @ti.kernel
    def _draw(self, particles: ti.template(), n_live: ti.template(), kind: ti.i32, body_lo: ti.i32, body_hi: ti.i32):
        r = self.radius
        for i in range(n_live[None]):
            k = particles[i].kind
            if k == kind or (kind == WALL and k == DUMMY) or (kind == FLUID and k == INFLOW):
                col = ti.math.vec3(WALL_GREY)
                if body_lo <= particles[i].id < body_hi:
                    col = ti.math.vec3(BODY_RED)
                if kind == FLUID:
                    col = self.colormap(particles[i].v.norm() / self.speed_max)
                px = (particles[i].x.x - self.view.x0) * self.scale
                py = (self.view.y1 - particles[i].x.y) * self.scale
                for a, b in ti.ndrange((ti.floor(py - r, ti.i32), ti.floor(py + r, ti.i32) + 1),
                                       (ti.floor(px - r, ti.i32), ti.floor(px + r, ti.i32) + 1)):
                    if 0 <= a < self.view_height and 0 <= b < self.width:
                        if (a + 0.5 - py) ** 2 + (b + 0.5 - px) ** 2 <= r * r:
                            self.image[a, b] = ti.cast(col * 255.0 + 0.5, ti.u8)

    @ti.kernel
    def _clear(self):
        for a, b in self.image:
            self.image[a, b] = ti.cast(ti.math.vec3(BACKGROUND) * 255.0, ti.u8)

    def _legend_strip(self) -> np.ndarray:
        """Colour bar with ticks and units, drawn once."""
        strip = Image.new("RGB", (self.width, LEGEND_HEIGHT), (255, 255, 255))
        bar_x0, bar_x1 = int(self.width * 0.35), int(self.width * 0.95)
        bar = (colormap_host(np.linspace(0, 1, bar_x1 - bar_x0)) * 255).astype(np.uint8)
        strip_arr = np.array(strip)
        strip_arr[6:20, bar_x0:bar_x1] = bar[None, :, :]
        strip = Image.fromarray(strip_arr)
        draw = ImageDraw.Draw(strip)
        font = _font(13)
        for k in range(5):
            frac = k / 4
            x = bar_x0 + frac * (bar_x1 - bar_x0 - 1)
            draw.line([(x, 20), (x, 24)], fill=(0, 0, 0))
            label = f"{frac * self.speed_max:.3g}"
            draw.text((x, 26), label, fill=(0, 0, 0), font=font, anchor="ma")
        draw.text((bar_x0 - 8, 13), "speed |u| [m/s]", fill=(0, 0, 0), font=font, anchor="rm")
        return np.array(strip)

    def frame(self, state, t: float) -> np.ndarray:
        """The current frame as an (height, width, 3) uint8 array: the flow, then the legend and time."""
        self._clear()
        self._draw(state.particles, state.n_live, WALL, *self.bodies)
        self._draw(state.particles, state.n_live, FLUID, *self.bodies)
        out = np.concatenate([self.image.to_numpy(), self.legend], axis=0)
        img = Image.fromarray(out)
        ImageDraw.Draw(img).text((8, self.view_height + 13), f"t = {t:7.3f} s", fill=(0, 0, 0),
                                 font=_font(15), anchor="lm")
        return np.array(img)
