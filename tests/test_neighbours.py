"""Neighbour search by counting sort and neighbour lists equals brute force, with particles on cell
edges and outside, across the seam of a periodic domain, after moves within half the skin, with
lists that must grow, and without the dummies for the sums they take no part in."""
import numpy as np
import pytest
import taichi as ti

from tmps.errors import InputError
from tmps.geometry import Box
from tmps.kinds import Kind
from tmps.neighbours import NeighbourGrid
from tmps.state import ParticleState


def brute_force(x, re, period=None):
    rij = x[:, None, :] - x[None, :, :]
    if period is not None:
        rij[..., 0] -= period * np.round(rij[..., 0] / period)
    d = np.linalg.norm(rij, axis=-1)
    return (d > 0) & (d < re)


def load(state, x, kinds=None):
    n = len(x)
    state.particles.from_numpy({
        "x": x.astype(np.float32), "v": np.zeros((n, 2), np.float32),
        "p": np.zeros(n, np.float32), "n": np.zeros(n, np.float32),
        "kind": np.zeros(n, np.int32) if kinds is None else kinds.astype(np.int32),
        "id": np.arange(n, dtype=np.int32)})
    state.n_live[None] = n


def neighbour_moments(state, grid, without_dummies=False):
    """count, sum of ids, of ids^2 and of ids^3 of each particle's neighbours, by particle id"""
    moments = ti.Vector.field(4, ti.f64, shape=state.capacity)

    @ti.func
    def id_moments(i, j, rij, r, inv_r):  # terms must be pure: the sum masks candidates rather than branching
        k = ti.cast(state.particles[j].id, ti.f64)
        return ti.Vector([1.0, k, k * k, k * k * k], ti.f64)

    @ti.kernel
    def gather_neighbours(lists: ti.template()):
        for i in range(state.n_live[None]):
            zero = ti.Vector([0.0, 0.0, 0.0, 0.0], ti.f64)
            if ti.static(without_dummies):
                moments[state.particles[i].id] = grid.neighbour_sum_without_dummies(lists, state.particles, i,
                                                                                    id_moments, zero)
            else:
                moments[state.particles[i].id] = grid.neighbour_sum(lists, state.particles, i, id_moments, zero)

    gather_neighbours(grid.lists)
    return moments.to_numpy()


def assert_moments(got, near, alive):
    for pid in np.flatnonzero(alive):
        ids = np.flatnonzero(near[pid] & alive).astype(np.float64)
        expected = [len(ids), ids.sum(), (ids**2).sum(), (ids**3).sum()]
        np.testing.assert_array_equal(got[pid], expected, err_msg=f"particle {pid}")


def test_binning_matches_brute_force_with_edge_and_outside_particles():
    rng = np.random.default_rng(1)
    re = 0.021
    domain = Box(0.0, 0.0, 0.3, 0.2)
    cell = NeighbourGrid.cell_size(re)
    inside = rng.uniform([0, 0], [0.3, 0.2], size=(1500, 2))
    # exactly on cell edges and corners
    edges = np.array([[i * cell, j * cell] for i in range(0, 5) for j in range(0, 5)])
    # clusters: many particles in one cell (no cap may drop any)
    cluster = 0.1 + rng.uniform(0, 0.3 * cell, size=(60, 2))
    outside = np.array([[-0.01, 0.1], [0.31, 0.1], [0.1, -1e-4], [0.1, 0.2000001], [5.0, 5.0], [np.nan, 0.1],
                        [np.inf, 0.0]])
    x = np.concatenate([inside, edges, cluster, outside])
    n = len(x)
    state = ParticleState(n)
    grid = NeighbourGrid(domain, re, n)
    load(state, x)
    grid.build_lists(state)
    assert grid.cell == (cell, cell)
    got = neighbour_moments(state, grid)

    x32 = x.astype(np.float32).astype(np.float64)
    lo, hi = np.array(grid.origin), np.array(grid.origin) + cell * np.array([grid.nx, grid.ny])
    alive = np.all(np.isfinite(x32), axis=1) & np.all((x32 >= lo) & (x32 < hi), axis=1)
    assert state.n_live[None] == alive.sum()
    assert grid.n_left[None] == n - alive.sum()
    assert grid.n_nonfinite[None] == 2

    live_ids = state.particles.id.to_numpy()[: state.n_live[None]]
    assert sorted(live_ids) == sorted(np.flatnonzero(alive))
    assert_moments(got, brute_force(np.where(np.isfinite(x32), x32, 1e9), re), alive)
    assert got[alive, 0].max() >= 50  # the cluster: many particles per cell, none dropped


def test_records_are_sorted_by_cell_and_keep_their_data():
    rng = np.random.default_rng(2)
    domain = Box(0.0, 0.0, 0.1, 0.1)
    n = 500
    x = rng.uniform(0, 0.1, size=(n, 2)).astype(np.float32)
    v = rng.normal(size=(n, 2)).astype(np.float32)
    state = ParticleState(n)
    grid = NeighbourGrid(domain, 0.01, n)
    state.particles.from_numpy({"x": x, "v": v, "p": x[:, 0] * 7, "n": np.zeros(n, np.float32),
                                "kind": np.arange(n, dtype=np.int32) % 3, "id": np.arange(n, dtype=np.int32)})
    state.n_live[None] = n
    grid.bin(state)
    snap = state.snapshot()
    ids = snap["id"]
    np.testing.assert_array_equal(snap["x"], x[ids])
    np.testing.assert_array_equal(snap["v"], v[ids])
    np.testing.assert_array_equal(snap["kind"], ids % 3)
    cells = np.floor(snap["x"] / np.array(grid.cell)).astype(int)
    cell_id = cells[:, 1] * grid.nx + cells[:, 0]
    assert np.all(np.diff(cell_id) >= 0)
    # within a cell the previous order is kept (deterministic sums)
    same = np.diff(cell_id) == 0
    assert np.all(np.diff(ids)[same] > 0)


def test_periodic_grid_wraps_positions_and_finds_neighbours_across_the_seam():
    rng = np.random.default_rng(3)
    re, period = 0.021, 0.1
    domain = Box(0.0, 0.0, period, 0.05)
    inside = rng.uniform([0, 0], [period, 0.05], size=(600, 2))
    # at the seam, and a little past either end (moved since the last bin): wrapped, not lost
    seam = np.array([[0.0, 0.02], [1e-4, 0.03], [period - 1e-4, 0.03], [-0.002, 0.01], [period + 0.003, 0.01]])
    x = np.concatenate([inside, seam])
    n = len(x)
    state = ParticleState(n)
    grid = NeighbourGrid(domain, re, n, periodic_x=True)
    assert grid.nx == 9 and abs(grid.cell[0] * grid.nx - period) < 1e-12  # the cells tile the period
    load(state, x)
    grid.build_lists(state)
    assert state.n_live[None] == n and grid.n_left[None] == 0
    snap = state.snapshot()
    wrapped = np.empty_like(x)
    wrapped[snap["id"]] = snap["x"]
    assert np.all((wrapped[:, 0] >= 0.0) & (wrapped[:, 0] < period))
    np.testing.assert_allclose(wrapped[-2:, 0], [period - 0.002, 0.003], atol=1e-6)
    got = neighbour_moments(state, grid)
    near = brute_force(wrapped.astype(np.float64), re, period)
    across = near & (np.abs(wrapped[:, None, 0] - wrapped[None, :, 0]) > period / 2)
    assert across.sum() > 100  # many pairs are neighbours only through the seam
    assert_moments(got, near, np.ones(n, bool))


def test_periodic_search_between_bins_sees_particles_just_past_the_seam():
    """Between builds a particle may have moved up to half the skin past either end of the period
    (the solver rebuilds the lists only when some particle moved further): the lists must still hold
    its pairs."""
    rng = np.random.default_rng(4)
    re, period, skin = 0.021, 0.1, 0.004
    domain = Box(0.0, 0.0, period, 0.05)
    x = rng.uniform([0, 0], [period, 0.05], size=(500, 2))
    n = len(x)
    state = ParticleState(n)
    grid = NeighbourGrid(domain, re, n, skin=skin, periodic_x=True)
    load(state, x)
    grid.build_lists(state)
    full = state.particles.to_numpy()
    xs = full["x"][:n].astype(np.float64)
    near_left, near_right = xs[:, 0] < 0.25 * skin, xs[:, 0] > period - 0.25 * skin
    xs[near_left, 0] -= 0.35 * skin  # now past x = 0
    xs[near_right, 0] += 0.35 * skin  # and past x = period
    xs += rng.uniform(-0.1 * skin, 0.1 * skin, size=xs.shape)  # and everyone a little (|move| < skin / 2)
    assert near_left.sum() >= 3 and near_right.sum() >= 3
    full["x"][:n] = xs.astype(np.float32)
    state.particles.from_numpy(full)  # moved, not re-binned
    assert grid.largest_move(state) < 0.5 * skin
    got = neighbour_moments(state, grid)
    order = full["id"][:n]
    moved = np.empty_like(xs)
    moved[order] = full["x"][:n].astype(np.float64)
    assert_moments(got, brute_force(moved, re, period), np.ones(n, bool))


def test_lists_that_would_overflow_grow_and_miss_nothing():
    """A dense cluster holds far more neighbours than the lists' starting width: the build finds the
    longest list, grows the lists and builds them again, so no neighbour is cut off."""
    rng = np.random.default_rng(5)
    re, skin = 0.021, 0.005
    domain = Box(0.0, 0.0, 0.2, 0.2)
    spread = rng.uniform([0, 0], [0.2, 0.2], size=(400, 2))
    cluster = 0.1 + rng.uniform(0, 0.01, size=(120, 2))
    x = np.concatenate([spread, cluster])
    n = len(x)
    state = ParticleState(n)
    grid = NeighbourGrid(domain, re, n, skin=skin, list_width=8)
    load(state, x)
    grid.build_lists(state)
    assert grid.growths >= 1 and grid.lists.width >= grid.longest[None] >= 120
    counts = grid.lists.count.to_numpy()[:n]
    snap = state.snapshot()
    within_list_radius = brute_force(snap["x"].astype(np.float64), re + skin)
    np.testing.assert_array_equal(counts, within_list_radius.sum(axis=1))  # every list complete
    got = neighbour_moments(state, grid)
    placed = np.empty_like(x)
    placed[snap["id"]] = snap["x"]
    assert_moments(got, brute_force(placed.astype(np.float64), re), np.ones(n, bool))


def test_periodic_domain_narrower_than_the_window_is_refused():
    with pytest.raises(InputError, match="periodic domain must be at least"):
        NeighbourGrid(Box(0.0, 0.0, 0.04, 0.05), 0.021, 10, periodic_x=True)


def test_packed_lists_hold_the_dummies_last_and_the_sums_without_them_skip_them():
    """Each packed list holds the row's neighbours that are not DUMMY first, then its DUMMY ones, each
    part in the row's order; the sum without dummies sees exactly the pairs closer than r_e that are
    not dummies, and the whole sum every pair."""
    rng = np.random.default_rng(6)
    re, skin = 0.021, 0.005
    domain = Box(0.0, 0.0, 0.2, 0.1)
    x = rng.uniform([0, 0], [0.2, 0.1], size=(700, 2))
    kinds = np.where(x[:, 1] < 0.02, int(Kind.DUMMY), np.where(x[:, 1] < 0.03, int(Kind.WALL), int(Kind.FLUID)))
    n = len(x)
    state = ParticleState(n)
    grid = NeighbourGrid(domain, re, n, skin=skin)
    load(state, x, kinds)
    grid.build_lists(state)
    snap = state.snapshot()
    lists = grid.lists
    count, rows = lists.count.to_numpy()[:n], lists.rows.to_numpy()[:n]
    start, index, dummies_from = lists.start.to_numpy(), lists.index.to_numpy(), lists.dummies_from.to_numpy()
    dummy = snap["kind"] == int(Kind.DUMMY)
    mixed = 0
    for i in range(n):
        row = rows[i, :count[i]]
        packed = index[start[i]:start[i + 1]]
        np.testing.assert_array_equal(packed, np.concatenate([row[~dummy[row]], row[dummy[row]]]), err_msg=f"slot {i}")
        assert dummies_from[i] - start[i] == np.count_nonzero(~dummy[row])
        mixed += bool(dummy[row].any() and (~dummy[row]).any())
    assert mixed > 50  # many lists hold both
    placed = np.empty_like(x)
    placed[snap["id"]] = snap["x"]
    near = brute_force(placed.astype(np.float64), re)
    is_dummy = np.zeros(n, bool)
    is_dummy[snap["id"][dummy]] = True
    whole, without = neighbour_moments(state, grid), neighbour_moments(state, grid, without_dummies=True)
    for pid in np.flatnonzero(~is_dummy):  # dummies have no list
        for got, ids in ((whole, np.flatnonzero(near[pid])), (without, np.flatnonzero(near[pid] & ~is_dummy))):
            ids = ids.astype(np.float64)
            np.testing.assert_array_equal(got[pid], [len(ids), ids.sum(), (ids**2).sum(), (ids**3).sum()],
                                          err_msg=f"particle {pid}")
    assert (whole[~is_dummy, 0] > without[~is_dummy, 0]).sum() > 50
