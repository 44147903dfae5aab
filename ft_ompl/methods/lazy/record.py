"""Lazy recoverability's registration (docs/design.md §14, §17)."""

from __future__ import annotations

from ft_ompl.methods.lazy import planfile, recheck, runtime
from ft_ompl.plans.method import MethodRecord
from ft_ompl.plans.result import PlanResult, budget_note

__all__ = ["RECORD"]

SUMMARY = "lazy recoverability (any arm): every checked state recoverable after every failure-prone lock"


def describe(result: PlanResult) -> list[str]:
    """The candidates it checked and how every state's recoveries were found."""
    st = result.stats
    how = ", ".join(f"{st.get('lazy_recoveries_' + way, 0)} {way}" for way in ("reused", "straight", "planned", "failed"))
    line = (f"  lazy recoverability: {st.get('lazy_candidates')} candidate(s), {st.get('lazy_states_checked', 0)} "
            f"states checked; recoveries {how}; {st.get('lazy_forbidden_balls', 0)} forbidden ball(s)")
    return ([line] if "lazy_candidates" in st else []) + budget_note(result)


RECORD = MethodRecord(name="lazy", summary=SUMMARY, planner="ft_ompl.methods.lazy.ompl:plan_on_setup",
                      codec=planfile.CODEC, describe=describe, runtime_hook=runtime.hook, recheck=recheck.recheck,
                      draws_ompl_random=True, any_redundancy=True)
