"""Greedy thinning of a point set from its close pairs, compiled: the self-motion set sampler
(`ft_ompl.selfmotion.sets`) thins every expansion round, and a Python loop over the hundreds of
thousands of pairs a round finds was a sixth of a spatial set's sampling time."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["greedy_keep"]


@njit(cache=True)
def greedy_keep(first, second, n):
    """(n,) bool, the points a greedy thinning keeps: in index order, a point still kept drops
    every later point it is close to. `first`, `second` (P,) int64 are the close pairs, with
    first[k] < second[k] (as scipy's `query_pairs` gives them), in any order."""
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
