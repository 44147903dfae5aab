"""The unprotected reference's registration (docs/design.md §7, §17)."""

from __future__ import annotations



from ft_ompl.methods.rrtconnect import planfile
from ft_ompl.plans.method import MethodRecord, StudyFields
from ft_ompl.plans.result import PlanResult, budget_note

__all__ = ["RECORD"]

SUMMARY = "unprotected reference: OMPL's RRTConnect, a plain path without a certificate"


def describe(result: PlanResult) -> list[str]:
    """What was checked on the way: every state of a plain path, nothing after a failure."""
    st = result.stats
    if result.path is None:
        return budget_note(result)
    return [f"  plain path of {len(result.path)} states"
            + (f" ({st['states_checked']} configurations collision checked while planning)"
               if st.get("states_checked") is not None else "")
            + "; no recovery is planned for any lock"]


STUDY_FIELDS = StudyFields(prefix="rrt", fields={"rrt_ms": "timings.total"}, found_is_path=True)


RECORD = MethodRecord(name="rrtconnect", summary=SUMMARY, planner="ft_ompl.methods.rrtconnect.ompl:plan_on_setup",
                      codec=planfile.CODEC, describe=describe, study_fields=STUDY_FIELDS,
                      study_injection_prefix="rrt", draws_ompl_random=True, any_redundancy=True)
