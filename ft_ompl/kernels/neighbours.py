"""Neighbour queries of the self-motion set sampler (`ft_ompl.selfmotion.sets`), compiled.

Distances are max-norm in joint space, on the circle for the wrapping joints. A set of an arm
without joint limits holds 25,000–30,000 samples, and the sampler asks three things of them many
times: which new steps lie near a kept sample (every expansion round), which pairs of a batch are
close (the thinning of every round) and which pairs of the whole set lie within the linking
distance (its components). A KD-tree would be rebuilt every round over every kept sample and
traversed in seven dimensions, for a set that is only two-dimensional.

Here the samples are binned instead on a grid over three of the joints (`sample_grid`: those whose
values fill the most cells), with cells at least as wide as the query distance: two points within
it lie in the same or neighbouring cells of every joint, so a query compares a point only with
the samples of its 27 neighbouring cells (fewer for a joint with one or two cells), and then
exactly, in every joint. The occupied cells sit in a hash table, so a build is linear in the
samples. Against scipy's KD-tree, a PA-10 set takes about half the time to sample, with the same
samples (docs/design.md §21).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["greedy_keep", "close_pairs", "sample_grid", "near_grid"]

_TWO_PI = 2.0 * math.pi
_INV_TWO_PI = 1.0 / _TWO_PI
_MAX_CELLS = 1 << 20  # per grid joint: three of them keep a cell's key inside int64
_MARGIN = 1.0 + 1e-9  # cells a little wider than the distance: rounding cannot skip a cell


@njit(cache=True)
def greedy_keep(first, second, n):
    """(n,) bool, the points a greedy thinning keeps: in index order, a point still kept drops
    every later point it is close to. `first`, `second` (P,) int64 are the close pairs, with
    first[k] < second[k], in any order."""
    start = np.zeros(n + 1, np.int64)
    for k in range(len(first)):
        start[first[k] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    later = np.empty(len(first), np.int64)
    fill = start[:n].copy()
    for k in range(len(first)):
        later[fill[first[k]]] = second[k]
        fill[first[k]] += 1
    keep = np.ones(n, np.bool_)
    for i in range(n):
        if keep[i]:
            for k in range(start[i], start[i + 1]):
                keep[later[k]] = False
    return keep


@njit(cache=True)
def _within(a, i, b, j, wraps, distance):
    """Whether rows a[i] and b[j] lie within `distance` (max-norm; on the circle where `wraps`)."""
    for k in range(a.shape[1]):
        t = abs(a[i, k] - b[j, k])
        if t > distance:
            if not wraps[k]:
                return False
            if t >= _TWO_PI:  # another representative: the modulo, which costs (rare)
                t = t % _TWO_PI
            if min(t, _TWO_PI - t) > distance:
                return False
    return True


@njit(cache=True)
def _slot(table, key):
    """The slot of `key` in an open-addressing table of keys (-1: empty), or the empty slot where
    it would go."""
    mask = len(table) - 1
    s = np.int64((np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(32)) & mask
    while table[s] != -1 and table[s] != key:
        s = (s + 1) & mask
    return s


@njit(cache=True)
def _cell_unclamped(x, wraps, lo, per, cells):
    """The cell of one coordinate; outside [0, cells) for a query beyond a joint's samples."""
    if wraps:
        return min(int(math.floor((x - _TWO_PI * math.floor(x * _INV_TWO_PI)) * per)), cells - 1)
    return int(math.floor((x - lo) * per))


@njit(cache=True)
def sample_grid(q, wraps, distance):
    """The grid of the samples q (N, n), for `close_pairs` and `near_grid` queries within
    `distance` or less: (joints (3,) int64, -1 for a dimension left out; cells (3,) per
    dimension; lo (3,) and per (3,), the cells per radian; a hash table of the occupied cells'
    keys (T,) and, per slot, the cell's index (T,); starts (U + 1,) where each cell begins in
    `order` (N,), the samples grouped by cell in index order). The three joints are those whose
    values fill the most cells of the query distance (counted on at most 4,096 samples: the
    choice only decides the speed)."""
    n_pts, n = q.shape
    every = max(1, n_pts // 4096)
    occupied = np.zeros(n, np.int64)
    lo_all = np.zeros(n)
    width_all = np.ones(n)
    cells_all = np.ones(n, np.int64)
    for k in range(n):
        if wraps[k]:
            m = int(min(float(_MAX_CELLS), math.floor(_TWO_PI / max(distance * _MARGIN, 1e-300))))
            width_all[k] = _TWO_PI / max(m, 1)
            cells_all[k] = max(m, 1)
        elif n_pts:
            lo, hi = np.inf, -np.inf
            for i in range(n_pts):
                lo, hi = min(lo, q[i, k]), max(hi, q[i, k])
            w = max(distance * _MARGIN, (hi - lo) / (_MAX_CELLS - 1))
            w = w if w > 0.0 else 1.0  # every sample at one value: one cell
            lo_all[k], width_all[k] = lo, w
            cells_all[k] = min(_MAX_CELLS, int(math.floor((hi - lo) / w)) + 1)
        if cells_all[k] > 1:
            seen = np.zeros(cells_all[k], np.bool_)
            for i in range(0, n_pts, every):
                c = min(max(_cell_unclamped(q[i, k], wraps[k], lo_all[k], 1.0 / width_all[k], cells_all[k]), 0),
                        cells_all[k] - 1)
                if not seen[c]:
                    seen[c] = True
                    occupied[k] += 1
    joints = np.full(3, -1, np.int64)
    cells = np.ones(3, np.int64)
    lo3 = np.zeros(3)
    per3 = np.ones(3)
    ranked = np.argsort(-occupied, kind="mergesort")
    for d in range(min(3, n)):
        k = ranked[d]
        if cells_all[k] > 1:
            joints[d], cells[d], lo3[d], per3[d] = k, cells_all[k], lo_all[k], 1.0 / width_all[k]
    size = 16
    while size < 2 * n_pts:
        size *= 2
    table = np.full(size, -1, np.int64)
    index = np.empty(size, np.int64)
    cell_of = np.empty(n_pts, np.int64)
    count = np.zeros(n_pts + 1, np.int64)
    n_cells = 0
    for i in range(n_pts):
        key = _key(q, i, joints, wraps, lo3, per3, cells)
        s = _slot(table, key)
        if table[s] == -1:
            table[s], index[s] = key, n_cells
            n_cells += 1
        cell_of[i] = index[s]
        count[index[s] + 1] += 1
    starts = np.cumsum(count[: n_cells + 1])
    fill = starts[:n_cells].copy()
    order = np.empty(n_pts, np.int64)
    for i in range(n_pts):
        order[fill[cell_of[i]]] = i
        fill[cell_of[i]] += 1
    return joints, cells, lo3, per3, table, index, starts, order


@njit(cache=True)
def _key(q, i, joints, wraps, lo, per, cells):
    """The key of row q[i]'s cell (the grid's cells numbered with the first dimension fastest)."""
    key = 0
    for d in range(2, -1, -1):
        c = 0
        if joints[d] >= 0:
            k = joints[d]
            c = min(max(_cell_unclamped(q[i, k], wraps[k], lo[d], per[d], cells[d]), 0), cells[d] - 1)
        key = key * cells[d] + c
    return key


@njit(cache=True)
def _neighbour_cells(q, i, joints, wraps, lo, per, cells, out, first, count):
    """The keys of the distinct cells row q[i] can have neighbours in, into `out` (27,); returns
    how many. `first` (3, 3) and `count` (3,) are scratch: per dimension, its distinct cells."""
    for d in range(3):
        count[d] = 0
        if joints[d] < 0:
            first[d, 0], count[d] = 0, 1
            continue
        k, m = joints[d], cells[d]
        c = _cell_unclamped(q[i, k], wraps[k], lo[d], per[d], m)
        for o in (-1, 0, 1):
            if wraps[k]:
                if m < 3 and o != 0 and (m == 1 or o == -1):
                    continue  # one or two cells: each once
                first[d, count[d]] = (c + o) % m
                count[d] += 1
            elif 0 <= c + o < m:
                first[d, count[d]] = c + o
                count[d] += 1
    n = 0
    for a in range(count[2]):
        for b in range(count[1]):
            for e in range(count[0]):
                out[n] = (first[2, a] * cells[1] + first[1, b]) * cells[0] + first[0, e]
                n += 1
    return n


@njit(cache=True)
def close_pairs(q, wraps, distance):
    """(P, 2) int64, every pair i < j of rows of q (N, n) within `distance` (max-norm; on the
    circle for the joints where `wraps`), in no particular order."""
    joints, cells, lo, per, table, index, starts, order = sample_grid(q, wraps, distance)
    out = np.empty((max(16, 4 * len(q)), 2), np.int64)
    n_out = 0
    near, first, count = np.empty(27, np.int64), np.empty((3, 3), np.int64), np.empty(3, np.int64)
    for u in range(len(starts) - 1):
        head = order[starts[u]]
        own = _key(q, head, joints, wraps, lo, per, cells)
        for t in range(_neighbour_cells(q, head, joints, wraps, lo, per, cells, near, first, count)):
            if near[t] < own:
                continue  # each pair of cells once, from the lower key
            s = _slot(table, near[t])
            if table[s] == -1:
                continue
            v = index[s]
            for a in range(starts[u], starts[u + 1]):
                i = order[a]
                for b in range(starts[v] if v != u else a + 1, starts[v + 1]):
                    j = order[b]
                    if _within(q, i, q, j, wraps, distance):
                        if n_out == len(out):
                            grown = np.empty((2 * len(out), 2), np.int64)
                            grown[:n_out] = out
                            out = grown
                        out[n_out, 0], out[n_out, 1] = min(i, j), max(i, j)
                        n_out += 1
    return out[:n_out].copy()


@njit(cache=True)
def near_grid(samples, joints, cells, lo, per, table, index, starts, order, x, wraps, distance):
    """(M,) bool: which rows of x (M, n) lie within `distance` of some row of samples (N, n)
    (max-norm; on the circle for the joints where `wraps`), on their `sample_grid` (built for
    this distance or a larger one)."""
    found = np.zeros(len(x), np.bool_)
    near, first, count = np.empty(27, np.int64), np.empty((3, 3), np.int64), np.empty(3, np.int64)
    for p in range(len(x)):
        for t in range(_neighbour_cells(x, p, joints, wraps, lo, per, cells, near, first, count)):
            s = _slot(table, near[t])
            if table[s] == -1:
                continue
            v = index[s]
            for a in range(starts[v], starts[v + 1]):
                if _within(x, p, samples, order[a], wraps, distance):
                    found[p] = True
                    break
            if found[p]:
                break
    return found
