"""The compiled kernels as Python code calls them: ahead-of-time code where the install built it,
else numba's dispatcher (`ft_ompl.kernels.ahead_of_time`). numba code calls the dispatchers in
`chain`, `collision` and `fk` directly."""

from __future__ import annotations

from ft_ompl.kernels.ahead_of_time import Entry

__all__ = ["trace_run", "initial_tangent", "limit_crossing", "near_polyline", "chain_frames_batch",
           "robot_points_batch", "greedy_keep", "close_pairs", "sample_grid", "near_grid", "null_spaces",
           "states_clearance", "states_link_clearance", "paths_free", "monotone_paths_free"]

trace_run = Entry("chain.trace_run")
initial_tangent = Entry("chain.initial_tangent")
limit_crossing = Entry("chain.limit_crossing")
near_polyline = Entry("chain.near_polyline")
chain_frames_batch = Entry("fk.chain_frames_batch")
robot_points_batch = Entry("fk.robot_points_batch")
greedy_keep = Entry("neighbours.greedy_keep")
close_pairs = Entry("neighbours.close_pairs")
sample_grid = Entry("neighbours.sample_grid")
near_grid = Entry("neighbours.near_grid")
null_spaces = Entry("small_linalg.null_spaces")
states_clearance = Entry("collision.states_clearance")
states_link_clearance = Entry("collision.states_link_clearance")
paths_free = Entry("collision.paths_free")
monotone_paths_free = Entry("collision.monotone_paths_free")
