"""The fixed-path baseline's registration (docs/design.md §8, §17)."""

from __future__ import annotations

import numpy as np

from ft_ompl.methods.pk import planfile, recheck, runtime
from ft_ompl.methods.pk.stages import track_locked
from ft_ompl.plans.method import MethodRecord, StudyFields
from ft_ompl.plans.result import PlanResult, budget_note
from ft_ompl.scenario.definition import Scenario

__all__ = ["RECORD"]

SUMMARY = "fixed-path baseline (Paredis-Khosla): failure-tolerant postures along the straight Cartesian path"


def describe(result: PlanResult) -> list[str]:
    """The fixed Cartesian path and the work its preimages and alternate trajectories took."""
    st = result.stats
    if st.get("pk_path_points") is None:
        return budget_note(result)
    line = (f"  fixed Cartesian path: {st['pk_path_points']} points, {st.get('pk_points_computed', 0)} preimages "
            f"({st.get('pk_preimage_samples', 0)} postures), {st.get('pk_alternate_steps', 0)} alternate-trajectory "
            f"steps, {st.get('pk_validated_trajectories', 0)} trajectories validated")
    lines = [line]
    if st.get("pk_failure"):
        lines.append(f"  stopped: {st['pk_failure']}" + (f" at {100 * st['pk_blocked_at']:.0f}% of the Cartesian path"
                                                          if st.get("pk_blocked_at") is not None else ""))
    return lines + budget_note(result)


def warm_up(scenario: Scenario) -> None:
    """The locked-arm tracking kernels, once."""
    track_locked(scenario.robot, np.zeros((1, scenario.robot.n)), 0, scenario.start)


STUDY_FIELDS = StudyFields(prefix="pk", fields={
    "pk_failure": "stats.pk_failure", "pk_blocked_at": "stats.pk_blocked_at", "pk_ms": "timings.total",
    "pk_preimage_ms": "timings.preimages", "pk_backward_ms": "timings.backward", "pk_search_ms": "timings.search",
    **{f"pk_{k}": f"stats.pk_{k}" for k in ("path_points", "points_computed", "preimage_samples", "alternate_steps",
                                            "validated_trajectories", "acceptable_fraction", "regions", "repairs")}})


RECORD = MethodRecord(name="pk", summary=SUMMARY, planner="ft_ompl.methods.pk.ompl:plan_on_setup", codec=planfile.CODEC,
                      describe=describe, warm_up=warm_up, runtime_hook=runtime.hook, recheck=recheck.recheck,
                      continuum_paths=recheck.continuum_paths, study_fields=STUDY_FIELDS,
                      # its Cartesian straight line interpolates orientations: an axis task has none
                      task_kinds=("planar", "position", "pose"))
