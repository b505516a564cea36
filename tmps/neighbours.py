"""Neighbour search: a uniform grid of cells built by counting sort, and per-particle neighbour
lists with a skin that the step's neighbour passes reuse until the skin is used up.

``bin`` counts particles per cell, takes a prefix sum, scatters particle indices into cell order,
sorts each cell's indices (so the order, and every sum over neighbours, is deterministic) and
reorders the particle records by cell for memory locality. There is no cap on particles per cell.
A particle outside the grid (or with a non-finite position) goes to a last, never-visited bucket:
it is deactivated and counted in ``n_left``. VACANT slots (removed particles) go there uncounted.

``build_lists`` then lists, for every particle that takes part in a sum (all but DUMMY), every
particle within r_e + ``skin`` in cell order, and records the positions it saw (``x_ref``). The
build writes each list into a row of fixed width (``rows``); ``pack`` then lays the rows end to end
(compressed sparse rows: ``start``, ``index``), which the sums read, each list's DUMMY neighbours
after the others (``dummies_from``). The sums are bound by memory traffic, and the packed lists hold
only the entries in use (17 of a row's 32 in the dam break at l0 = 2 mm); the neighbour passes take
about a fifth less time over them. Dummies only complete the number density (eq. 10), so the sums
of the Laplacian (4) and the pressure gradient (3) stop where the dummies begin
(``neighbour_sum_without_dummies``): they read no particle's kind to mask them. While no particle has
moved more than skin / 2 since, every pair closer than r_e is in the lists (``neighbour_sum`` masks
the pairs farther than r_e), so the step re-bins only when the largest move passes skin / 2 (see
``Solver.step``). A list longer than the lists' width is never cut: ``build_lists`` finds the
longest, grows the lists to hold it and builds them again.

With ``periodic_x`` the domain's x-extent is one period: ``bin`` wraps positions into it, the cells
tile it exactly (their width is the period over a whole number of columns), the search window wraps
round the seam, and pair vectors take the nearest image.
"""
import math

import taichi as ti

from tmps.errors import require
from tmps.geometry import Box
from tmps.kinds import Kind
from tmps.runtime import serialize_light_loops

FLUID, WALL, DUMMY, INFLOW = int(Kind.FLUID), int(Kind.WALL), int(Kind.DUMMY), int(Kind.INFLOW)
GROWTH = 1.25  # a list that overflows grows to this times the longest list found


class NeighbourLists:
    """``rows[i, k]`` for k < ``count[i]``: the slots of particle i's neighbours, as the build writes
    them; ``index[start[i]:start[i + 1]]``: the same, packed end to end, which the sums read, those
    that are not DUMMY first and the DUMMY ones from ``dummies_from[i]`` on, each part in the rows' order. The
    lists live in a Taichi tree of their own, so that growing them replaces that tree and nothing else.
    A plain class (it has no kernels): a template argument of that kind costs less to launch with."""

    def __init__(self, capacity: int, width: int):
        self.capacity, self.width = int(capacity), int(width)
        builder = ti.FieldsBuilder()
        self.rows = ti.field(ti.i32)
        self.count = ti.field(ti.i32)
        self.start = ti.field(ti.i32)
        self.index = ti.field(ti.i32)
        self.dummies_from = ti.field(ti.i32)
        builder.dense(ti.ij, (self.capacity, self.width)).place(self.rows)
        builder.dense(ti.i, self.capacity).place(self.count, self.dummies_from)
        builder.dense(ti.i, self.capacity + 1).place(self.start)
        builder.dense(ti.i, self.capacity * self.width).place(self.index)
        self.tree = builder.finalize()

    def destroy(self) -> None:
        self.tree.destroy()


def lattice_neighbours(radius_over_l0: float) -> int:
    """Nodes of a perfect square lattice closer than ``radius_over_l0`` spacings to a node."""
    reach = int(math.ceil(radius_over_l0))
    return sum(1 for i in range(-reach, reach + 1) for j in range(-reach, reach + 1)
               if (i or j) and math.hypot(i, j) < radius_over_l0)


@ti.data_oriented
class NeighbourGrid:
    def __init__(self, domain: Box, re: float, capacity: int, skin: float = 0.0, cells_per_radius: int = 2,
                 periodic_x: bool = False, list_width: int = 0, moving_walls: bool = False):
        self.skin = float(skin)
        self.moving_walls = bool(moving_walls)  # WALL and DUMMY particles move too (rigid bodies)
        self.radius2 = (float(re) + self.skin) ** 2  # listed: closer than r_e + skin
        # Cells of (r_e + skin) / k, searched k cells either way: a (2k + 1)^2-cell window spans
        # (2 + 1/k) (r_e + skin) across, so k = 2 visits 31% fewer candidates than k = 1.
        self.reach = int(cells_per_radius)
        size = self.cell_size(re, skin, cells_per_radius)
        self.origin = (domain.x0, domain.y0)
        self.periodic = bool(periodic_x)
        self.period = float(domain.width)
        if self.periodic:
            self.nx = int(math.floor(domain.width / size))
            require(self.nx >= 2 * self.reach + 1, "domain width", domain.width,
                    f"a periodic domain must be at least {(2 * self.reach + 1) * size:.4g} m wide "
                    f"({2 * self.reach + 1} cells of (r_e + skin) / {self.reach})")
            self.cell = (domain.width / self.nx, size)
        else:
            self.nx = max(1, int(math.ceil(domain.width / size)))
            self.cell = (size, size)
        self.ny = max(1, int(math.ceil(domain.height / size)))
        self.n_cells = self.nx * self.ny
        self.re2 = float(re) * float(re)
        self.r2_floor = 1e-8 * self.re2  # keeps the weights finite where a pair is masked out
        self.serial = serialize_light_loops()
        dead = self.n_cells  # bucket of deactivated particles
        self.dead = dead
        self.count = ti.field(ti.i32, shape=dead + 1)
        self.start = ti.field(ti.i32, shape=dead + 2)  # start[c]..start[c+1] are cell c's slots
        self.row_total = ti.field(ti.i32, shape=self.ny + 1)
        self.cell_of_particle = ti.field(ti.i32, shape=capacity)
        self.order = ti.field(ti.i32, shape=capacity)
        self.n_left = ti.field(ti.i32, shape=())  # particles that left the grid, ever
        self.n_nonfinite = ti.field(ti.i32, shape=())  # of those, with a NaN or infinite position
        self.x_ref = ti.Vector.field(2, float, shape=capacity)  # positions when the lists were built
        self.longest = ti.field(ti.i32, shape=())  # the longest list found by the last build
        self.capacity = int(capacity)
        self.lists = NeighbourLists(capacity, list_width or self.default_width(re, skin))
        self.builds = 0  # list builds so far
        self.growths = 0  # times the lists grew

    @staticmethod
    def default_width(re: float, skin: float) -> int:
        """Room for half as many again as a perfect lattice puts within r_e + skin (l0 = r_e / 2.1)."""
        return int(math.ceil(1.5 * lattice_neighbours(2.1 * (1.0 + skin / re)))) + 2

    @staticmethod
    def cell_size(re: float, skin: float = 0.0, cells_per_radius: int = 2) -> float:
        return (float(re) + float(skin)) / int(cells_per_radius)

    @ti.func
    def cell_coords(self, x):
        return ti.floor((x - ti.math.vec2(self.origin)) / ti.math.vec2(self.cell), ti.i32)

    @ti.func
    def nearest_image(self, rij):
        if ti.static(self.periodic):
            rij.x -= self.period * ti.round(rij.x / self.period)
        return rij

    @ti.kernel
    def _bin(self, particles: ti.template(), scratch: ti.template(), n_live: ti.template()):
        self.bin_loops(particles, scratch, n_live)

    @ti.func
    def bin_loops(self, particles: ti.template(), scratch: ti.template(), n_live: ti.template()):
        n = n_live[None]
        # 1. cell of each particle, and the count per cell
        ti.loop_config(serialize=self.serial)
        for c in range(self.dead + 1):
            self.count[c] = 0
        ti.loop_config(serialize=self.serial)
        for i in range(n):
            x = particles[i].x
            if ti.static(self.periodic):
                x.x = self.origin[0] + (x.x - self.origin[0]) % self.period
                particles[i].x = x
            c = self.dead
            if particles[i].kind >= 0:  # VACANT slots go to the dead bucket uncounted
                if ti.math.isnan(x).any() or ti.math.isinf(x).any():
                    ti.atomic_add(self.n_nonfinite[None], 1)
                    ti.atomic_add(self.n_left[None], 1)
                else:
                    ij = self.cell_coords(x)
                    if ti.static(self.periodic):
                        ij.x = ti.min(ij.x, self.nx - 1)  # round-off at the seam
                    if 0 <= ij.x < self.nx and 0 <= ij.y < self.ny:
                        c = ij.y * self.nx + ij.x
                    else:
                        ti.atomic_add(self.n_left[None], 1)
            self.cell_of_particle[i] = c
            ti.atomic_add(self.count[c], 1)
        # 2. prefix sum: within rows, over the row totals, then the row offsets
        ti.loop_config(serialize=self.serial)
        for row in range(self.ny):
            s = 0
            for col in range(self.nx):
                c = row * self.nx + col
                self.start[c] = s
                s += self.count[c]
            self.row_total[row] = s
        total = 0
        ti.loop_config(serialize=True)
        for row in range(self.ny):
            offset = total
            total += self.row_total[row]
            self.row_total[row] = offset
        ti.loop_config(serialize=self.serial)
        for c in range(self.n_cells):
            self.start[c] += self.row_total[c // self.nx]
            self.count[c] = 0  # reused below as each cell's fill cursor
        self.start[self.dead] = total
        self.start[self.dead + 1] = total + self.count[self.dead]
        # 3. scatter particle indices into cell order; sort each cell (atomics fill in any order)
        ti.loop_config(serialize=self.serial)
        for i in range(n):
            c = self.cell_of_particle[i]
            if c < self.dead:
                self.order[self.start[c] + ti.atomic_add(self.count[c], 1)] = i
        if ti.static(not self.serial):  # a serial scatter already fills each cell in ascending order
            for c in range(self.n_cells):
                lo, hi = self.start[c], self.start[c + 1]
                for k in range(lo + 1, hi):  # insertion sort: a cell holds a handful of particles
                    key = self.order[k]
                    m = k - 1
                    while m >= lo and self.order[m] > key:
                        self.order[m + 1] = self.order[m]
                        m -= 1
                    self.order[m + 1] = key
        # 4. reorder the records by cell; particles in the dead bucket are dropped
        ti.loop_config(serialize=self.serial)
        for k in range(total):
            scratch[k] = particles[self.order[k]]
        ti.loop_config(serialize=self.serial)
        for k in range(total):
            particles[k] = scratch[k]
        n_live[None] = total

    def bin(self, state) -> None:
        """Sort ``state``'s live particles by cell; particles outside the grid are deactivated."""
        self._bin(state.particles, state.scratch, state.n_live)

    @ti.func
    def _collect(self, particles: ti.template(), lists: ti.template(), i, xi, first, last, count):
        """List the slots in [first, last) (one row's run of cells) closer than r_e + skin to i."""
        for j in range(first, last):
            rij = self.nearest_image(particles[j].x - xi)
            # branch-free: every candidate is written at the cursor, which moves on only for a neighbour
            lists.rows[i, ti.min(count, lists.width - 1)] = j
            count += ti.select((j != i) & (rij.dot(rij) < self.radius2), 1, 0)
        return count

    @ti.kernel
    def _build(self, particles: ti.template(), n_live: ti.template(), lists: ti.template()) -> ti.i32:
        self.build_loop(particles, n_live, lists)
        return self.longest[None]

    @ti.func
    def build_loop(self, particles: ti.template(), n_live: ti.template(), lists: ti.template()):
        """The rows of the lists, and in ``longest`` the longest list found (longer than the
        lists' width: the rows were cut, and the lists must grow)."""
        self.longest[None] = 0
        for i in range(n_live[None]):
            xi = particles[i].x
            self.x_ref[i] = xi
            count = 0
            if particles[i].kind != DUMMY:
                ij = self.cell_coords(xi)
                lo, hi = ij.x - self.reach, ij.x + self.reach
                for dy in ti.static(range(-self.reach, self.reach + 1)):
                    row = ij.y + dy
                    if 0 <= row < self.ny:
                        base = row * self.nx
                        count = self._collect(particles, lists, i, xi, self.start[base + ti.max(lo, 0)],
                                              self.start[base + ti.min(hi, self.nx - 1) + 1], count)
                        if ti.static(self.periodic):  # the part of the window past the seam wraps round
                            if lo < 0:
                                count = self._collect(particles, lists, i, xi, self.start[base + lo + self.nx],
                                                      self.start[base + self.nx], count)
                            elif hi >= self.nx:
                                count = self._collect(particles, lists, i, xi, self.start[base],
                                                      self.start[base + hi - self.nx + 1], count)
            lists.count[i] = ti.min(count, lists.width)
            ti.atomic_max(self.longest[None], count)

    def build_lists(self, state) -> None:
        """Bin ``state`` (see ``bin``), then list every particle's neighbours within r_e + skin,
        growing the lists until the longest fits, and pack them."""
        self.bin(state)
        longest = self._build(state.particles, state.n_live, self.lists)
        while longest > self.lists.width:
            self.grow(int(math.ceil(GROWTH * longest)))
            longest = self._build(state.particles, state.n_live, self.lists)
        self.pack(state)
        self.builds += 1

    @ti.kernel
    def _pack(self, particles: ti.template(), n_live: ti.template(), lists: ti.template()):
        self.pack_loops(particles, n_live[None], lists)

    @ti.func
    def pack_loops(self, particles: ti.template(), n, lists: ti.template()):
        """The rows of particles 0..n-1 packed end to end, each list's DUMMY neighbours last."""
        total = 0
        ti.loop_config(serialize=True)
        for i in range(n):
            lists.start[i] = total
            total += lists.count[i]
        lists.start[n] = total
        for i in range(n):
            m = lists.start[i]
            for part in ti.static(range(2)):  # 0: the neighbours that are not DUMMY, 1: the DUMMY ones
                if ti.static(part == 1):
                    lists.dummies_from[i] = m
                for k in range(lists.count[i]):
                    j = lists.rows[i, k]
                    if ti.select(particles[j].kind == DUMMY, 1, 0) == part:
                        lists.index[m] = j
                        m += 1

    def pack(self, state) -> None:
        """Pack the rows end to end (``start``, ``index``, ``dummies_from``) for ``state``'s live particles."""
        self._pack(state.particles, state.n_live, self.lists)

    def grow(self, width: int) -> None:
        """Replace the lists by wider ones (kernels that take them recompile once)."""
        self.lists.destroy()
        self.lists = NeighbourLists(self.capacity, width)
        self.growths += 1

    @ti.func
    def move_of(self, particles: ti.template(), i):
        """Particle i's distance from where the lists saw it, if it is of a kind that moves (FLUID or
        INFLOW, and WALL and DUMMY with ``moving_walls``); 0 otherwise."""
        k = particles[i].kind
        d = 0.0
        moves = (k == FLUID) | (k == INFLOW)
        if ti.static(self.moving_walls):
            moves |= (k == WALL) | (k == DUMMY)
        if moves:
            d = (particles[i].x - self.x_ref[i]).norm()
        return d

    @ti.kernel
    def _largest_move(self, particles: ti.template(), n_live: ti.template()) -> float:
        moved = 0.0
        for i in range(n_live[None]):
            ti.atomic_max(moved, self.move_of(particles, i))
        return moved

    def largest_move(self, state) -> float:
        """The largest distance a particle that moves has gone since the build."""
        return self._largest_move(state.particles, state.n_live)

    @ti.func
    def neighbour_sum(self, lists: ti.template(), particles: ti.template(), i, term: ti.template(), init):
        """Sum ``term(i, j, r_ij, |r_ij|, 1 / |r_ij|)`` over the listed particles j with 0 < |r_ij| < r_e.

        The lists are in cell order (rows of cells, then slots), so the order of every sum is
        deterministic. Exactly coincident particles (|r_ij| = 0) are skipped: the weights are
        singular. ``term`` must be free of side effects: it is evaluated for every listed particle
        and masked, which in a disordered flow is faster than an unpredictable branch.
        """
        return self._sum_listed(lists, particles, i, lists.start[i + 1], term, init)

    @ti.func
    def neighbour_sum_without_dummies(self, lists: ti.template(), particles: ti.template(), i, term: ti.template(),
                                      init):
        """``neighbour_sum`` over the listed particles that are not DUMMY, for the sums that dummies
        take no part in: the pairs, and their order, that a ``term`` masking the dummies to zero sums."""
        return self._sum_listed(lists, particles, i, lists.dummies_from[i], term, init)

    @ti.func
    def neighbour_min_without_dummies(self, lists: ti.template(), particles: ti.template(), i, value: ti.template(),
                                      init):
        """The least of ``init`` and ``value(j)`` over the listed particles j that are not DUMMY with
        0 < |r_ij| < r_e (as ``neighbour_sum_without_dummies`` visits them)."""
        least = init
        xi = particles[i].x
        for k in range(lists.start[i], lists.dummies_from[i]):
            j = lists.index[k]
            rij = self.nearest_image(particles[j].x - xi)
            r2 = rij.dot(rij)
            if (r2 > 0.0) & (r2 < self.re2):
                least = ti.min(least, value(j))
        return least

    @ti.func
    def _sum_listed(self, lists: ti.template(), particles: ti.template(), i, end, term: ti.template(), init):
        acc = init
        xi = particles[i].x
        for k in range(lists.start[i], end):
            acc = self._add_pair(particles, i, xi, lists.index[k], term, acc, init)
        return acc

    @ti.func
    def _add_pair(self, particles: ti.template(), i, xi, j, term: ti.template(), acc, init):
        rij = self.nearest_image(particles[j].x - xi)
        r2 = rij.dot(rij)
        inside = (r2 > 0.0) & (r2 < self.re2)
        inv_r = ti.rsqrt(ti.max(r2, self.r2_floor))
        return acc + ti.select(inside, term(i, j, rij, r2 * inv_r, inv_r), init * 0)
