"""A method stopped by its budget says so (`budget_exhausted`), apart from every negative answer:
in its status, its plan file, its CLI summary, its OMPL planner status (TIMEOUT) and the study."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ft_ompl.methods.registry import METHODS, method_record
from ft_ompl.methods.run import run_method
from ft_ompl.ompl_bridge.setup import scenario_setup
from ft_ompl.planfile.format import plan_from_json, plan_to_json
from ft_ompl.plans.result import PlanStatus
from ft_ompl.scenario.definition import load_scenario

SCENARIOS = Path(__file__).parent.parent / "scenarios"

# A planar scenario per method that the method answers, given its time, with something else.
CASES = {"surface": "planar3r_corridor", "pk": "planar3r_far_start", "grid": "planar3r_no_surface",
         "lazy": "planar3r_no_surface", "rrtconnect": "planar3r_corridor"}


def test_every_method_has_a_case_and_accepts_the_status_in_its_plan_files():
    assert set(CASES) == set(METHODS)
    for record in METHODS.values():
        assert "budget_exhausted" in record.codec.statuses, record.name


@pytest.mark.parametrize("method", sorted(CASES))
def test_a_budget_that_ends_at_once_gives_budget_exhausted(method):
    from ompl import base as ob

    sc = load_scenario(SCENARIOS / f"{CASES[method]}.toml")
    ctx = scenario_setup(sc)
    result = run_method(sc, ctx, method, 1e-9, clock="cpu")
    assert result.status is PlanStatus.BUDGET_EXHAUSTED, (result.status, result.reason)
    assert "time limit" in result.reason or "budget" in result.reason
    assert ctx.setup.getLastPlannerStatus().getStatus() == ob.PlannerStatus.TIMEOUT
    lines = method_record(method).describe(result)
    assert lines and not any("None" in line for line in lines), lines
    assert any("not a negative answer" in line for line in lines)
    back = plan_from_json(json.loads(json.dumps(plan_to_json(result))))  # the plan file reads back
    assert back.status is PlanStatus.BUDGET_EXHAUSTED and back.method == method


def test_plan_prints_a_budget_stop_as_such(capsys):
    from ft_ompl.cli import main

    assert main(["plan", str(SCENARIOS / "planar3r_corridor.toml"), "--method", "rrtconnect",
                 "--time-limit", "1e-9"]) == 0
    out = capsys.readouterr().out
    assert "budget_exhausted" in out and "not a negative answer" in out and "None" not in out


def test_a_search_that_ends_on_its_own_keeps_its_negative_answer():
    from ft_ompl.methods.run import plan

    result = plan(load_scenario(SCENARIOS / "planar3r_no_surface.toml"), "surface")
    assert result.status is PlanStatus.NO_SURFACE and "every feasible start and window was tried" in result.reason
    result = plan(load_scenario(SCENARIOS / "planar3r_corridor.toml"), "pk")
    assert result.status is PlanStatus.NO_TOLERANT_PATH and result.stats["pk_failure"] == "intolerant"


def _record(count: int, index: int, budget: bool) -> dict:
    return {"count": count, "index": index, "obstacles": count,
            "surface_status": "budget_exhausted" if budget else "no_surface", "surface_found": False,
            "pk_status": "budget_exhausted" if budget and index == 0 else "certified", "pk_found": not budget,
            "rrt_status": "unprotected", "rrt_found": True, "rrt_injections": 0, "rrt_recovered": 0,
            "scenario": {"name": f"r{count}-{index}"}, "steps": {}}


def test_the_study_counts_budget_stops_per_method_and_count_and_its_report_shows_them_and_the_budgets(tmp_path):
    from ft_ompl.study import StudySpec, StudyStore, summarize
    from ft_ompl.study.report import write_report

    records = [_record(0, 0, False), _record(0, 1, False), _record(4, 0, True), _record(4, 1, True)]
    summary = summarize(records)["per_count"]
    assert summary["0"]["surface_budget_stops"] == 0 and summary["4"]["surface_budget_stops"] == 2
    assert summary["4"]["pk_budget_stops"] == 1 and summary["4"]["pk_budget_stop_rate"] == 0.5
    assert summary["4"]["rrtconnect_budget_stops"] == 0
    assert summary["4"]["grid_budget_stops"] is None and summary["4"]["lazy_budget_stops"] is None  # not run
    db = tmp_path / "s.db"
    spec = StudySpec(counts=(0, 4), per_count=2, seed=5, time_limit=1.5, pk_time_limit=7.0)
    store = StudyStore(db, spec.identity())
    for r in records:
        store.add(r)
    store.close()
    md = Path(write_report(db, tmp_path / "report")["markdown"]).read_text()
    assert "## Stopped by the budget" in md
    table = md.split("## Stopped by the budget")[1].split("\n## ")[0]
    assert "| 4 | 2 | 2 | 1 |" in table and "| 0 | 2 | 0 | 0 |" in table
    assert "surface 1.5 s" in md and "Paredis-Khosla 7 s" in md and "RRTConnect 1.5 s" in md


def test_the_study_command_shows_the_methods_run_with_their_budget_stops():
    from ft_ompl.cli.study import per_count_table
    from ft_ompl.study import summarize

    records = [_record(0, 0, False), _record(0, 1, False), _record(4, 0, True), _record(4, 1, True)]
    head, zero, four = per_count_table(summarize(records)["per_count"])
    assert head.split()[:3] == ["obstacles", "n", "NC"]
    assert "surface stops" in head and "PK stops" in head and "lazy" not in head and "grid" not in head
    assert zero.split()[:2] == ["0", "2"] and four.split()[:2] == ["4", "2"]
    columns = [c.strip() for c in head.split("  ") if c.strip()]
    cells = dict(zip(columns, four.split()))
    assert cells["surface"] == "0.0%" and cells["surface stops"] == "2" and cells["PK stops"] == "1"
    lazy_only = [dict(r, lazy_status="budget_exhausted", lazy_found=False) for r in records]
    for r in lazy_only:
        for key in ("surface_status", "surface_found", "pk_status", "pk_found", "rrt_status", "rrt_found"):
            r.pop(key)
    head, *_ = per_count_table(summarize(lazy_only)["per_count"])
    assert "lazy stops" in head and "surface" not in head and "lazy CPU ms" in head


# --- budgets that hold: budget + 10 % + 50 ms of CPU time ---------------------------------------

# (method, bundled scenario, budget at least 10x below the CPU the method needs there to answer
# on its own: a method that answers inside the budget on a fast machine says nothing about it)
HOLDING = [("pk", "iiwa_pick_place", 0.05), ("grid", "planar3r_no_surface", 0.05),
           ("rrtconnect", "planar3r_corridor", 0.001), ("surface", "pa10_down", 0.05),
           ("surface", "panda_pick_place", 0.05), ("lazy", "iiwa_pick_place", 0.01),
           ("lazy", "panda_pick_place", 0.01)]


def _cpu_of_a_budget_stop(method: str, name: str, budget: float) -> tuple[PlanStatus, float]:
    import gc
    import time

    from ft_ompl.methods.warmup import warm_up

    sc = load_scenario(SCENARIOS / f"{name}.toml")
    warm_up(sc, method_record(method).warm_up)
    run_method(sc, scenario_setup(sc), method, budget, clock="cpu")  # whatever compiles on a first run
    ctx = scenario_setup(sc)
    # A full collection of what the suite's earlier tests left (numba's compiler objects after a
    # cold cache) can take a tenth of a second; it is not the method's, so it happens before.
    gc.collect()
    gc.disable()
    try:
        c0 = time.process_time()
        result = run_method(sc, ctx, method, budget, clock="cpu")
        return result.status, time.process_time() - c0
    finally:
        gc.enable()


@pytest.mark.parametrize("method,name,budget", HOLDING)
def test_a_method_returns_within_its_budget(method, name, budget):
    """Budget + 10 % + 50 ms of CPU time. The best of three runs counts: on a shared machine a
    run's CPU time also holds page faults that another process's memory pressure causes (the
    grid allocates its 46-million-box map), which no budget check can prevent."""
    runs = [_cpu_of_a_budget_stop(method, name, budget) for _ in range(3)]
    assert all(status is PlanStatus.BUDGET_EXHAUSTED for status, _ in runs), runs
    cpu = min(c for _, c in runs)
    assert cpu <= budget * 1.1 + 0.05, f"{method}: {cpu:.3f} s of CPU for a {budget} s budget"
