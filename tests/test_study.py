import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ft_ompl.cli import main
from ft_ompl.study import (REPORT_TABLES, StudyMismatch, StudySpec, StudyStore, parse_counts, run_study,
                           study_scenario, summarize, write_report)

ROOT = Path(__file__).parent.parent
# A tiny study: three obstacle counts, two scenarios each, the two deterministic planners.
ARGS = ["--obstacles", "0:8:4", "--per", "2", "--seed", "11", "--methods", "surface,pk"]
SPEC = StudySpec(counts=(0, 4, 8), per_count=2, seed=11, methods=("surface", "pk"))
# Everything in a record that is not a timing (timings differ between runs).
OUTCOME_KEYS = ("start_manifolds", "goal_manifolds", "start_length_deg", "goal_length_deg", "start_free_fraction",
                "goal_free_fraction", "nc_satisfied", "nc_start_fraction", "window_length_deg", "surface_status",
                "surface_linear_evaluations", "surface_quadratic_evaluations", "pk_status", "pk_failure",
                "pk_alternate_steps", "pk_path_points", "obstacles")


def outcomes(records):
    return {(r["count"], r["index"]): tuple(r.get(k) for k in OUTCOME_KEYS) for r in records}


def table(summary):
    """The per-count table without timing columns."""
    return {c: {k: v for k, v in row.items() if "_ms" not in k} for c, row in summary["per_count"].items()}


def cli(*args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "ft_ompl.cli", *args], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted process-pool run of the tiny study."""
    db = tmp_path_factory.mktemp("study") / "reference.db"
    proc = cli("study", *ARGS, "--db", str(db), "--workers", "2", "--json")
    out, _ = proc.communicate(timeout=240)
    assert proc.returncode == 0
    return db, json.loads(out)


def test_parse_counts():
    assert parse_counts("0:20:2") == (0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20)
    assert parse_counts("3:5") == (3, 4, 5)
    assert parse_counts("8,0,4") == (0, 4, 8)
    for bad in ("a:b", "5:1", "0:4:0", "-2,3", ""):
        with pytest.raises(ValueError):
            parse_counts(bad)


def test_scenarios_are_seeded_per_count_and_index():
    a = study_scenario(11, 4, 1)
    assert study_scenario(11, 4, 1).source == a.source
    assert study_scenario(11, 4, 0).source != a.source and study_scenario(12, 4, 1).source != a.source
    assert len(a.obstacles) == 4
    x_s = np.asarray(a.start.position)
    assert x_s[1] == 0.0 and 100.0 <= x_s[0] <= 200.0


def test_json_contract(reference):
    _, summary = reference
    assert set(summary["per_count"]) == {"0", "4", "8"}
    for row in summary["per_count"].values():
        assert row["n"] == 2
        for key in ("nc_rate", "surface_rate", "pk_rate"):
            assert 0.0 <= row[key] <= 1.0
        assert "rrtconnect_ft_rate" in row and row["rrtconnect_ft_rate"] is None  # not run in this study
        assert row["surface_rate"] <= row["nc_rate"]  # the NC is necessary for a surface


def test_killed_run_resumes_to_the_same_table_without_duplicates(reference, tmp_path):
    ref_db, ref = reference
    db = tmp_path / "killed.db"
    proc = cli("study", *ARGS, "--db", str(db), "--workers", "1", start_new_session=True)
    deadline = time.time() + 120
    rows = 0
    while time.time() < deadline and proc.poll() is None:
        if db.exists():
            try:
                rows = sqlite3.connect(str(db)).execute("SELECT COUNT(*) FROM scenarios").fetchone()[0]
            except sqlite3.OperationalError:
                rows = 0
            if rows >= 2:
                break
        time.sleep(0.05)
    assert proc.poll() is None, "the study finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the runner and its workers, mid-run
    proc.wait()
    done = sqlite3.connect(str(db)).execute("SELECT COUNT(*) FROM scenarios").fetchone()[0]
    assert 2 <= done < 6
    resumed = cli("study", *ARGS, "--db", str(db), "--workers", "1", "--json")
    out, _ = resumed.communicate(timeout=240)
    assert resumed.returncode == 0
    summary = json.loads(out)
    assert table(summary) == table(ref)
    con = sqlite3.connect(str(db))
    assert con.execute("SELECT COUNT(*), COUNT(DISTINCT obstacle_count || ':' || idx) FROM scenarios").fetchone() == (6, 6)
    assert con.execute("SELECT COUNT(*) FROM steps").fetchone()[0] == 6 * 5
    store = StudyStore(db)
    assert outcomes(store.records()) == outcomes(StudyStore(ref_db).records())


def test_a_local_dask_cluster_gives_the_process_pool_results(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    ref_db, ref = reference
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        summary = run_study(SPEC, tmp_path / "dask.db", scheduler=cluster.scheduler_address, progress=False)
    assert summary["errors"] == 0 and summary["ompl_unseeded"] == 0
    assert table(summary) == table(ref)
    assert outcomes(StudyStore(tmp_path / "dask.db").records()) == outcomes(StudyStore(ref_db).records())


def test_a_database_of_other_settings_is_refused(reference, capsys):
    ref_db, _ = reference
    with pytest.raises(StudyMismatch):
        StudyStore(ref_db, StudySpec(counts=(0,), per_count=1, seed=99, methods=("surface", "pk")).identity())
    assert main(["study", *ARGS[:-1], "surface", "--db", str(ref_db)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def _fixture_record(count: int, index: int, rng: np.random.Generator, grid: bool = True) -> dict:
    nc = bool(rng.uniform() < 0.7)
    surface = nc and bool(rng.uniform() < 0.7)
    pk = bool(rng.uniform() < 0.4)
    rrt = bool(rng.uniform() < 0.9)
    return {
        "count": count, "index": index, "ompl_seeded": True, "obstacles": count,
        "start_manifolds": 1, "goal_manifolds": 2, "start_length_deg": 900 + 10 * index, "goal_length_deg": 800.0,
        "trace_ms": 2.0, "start_free_fraction": 0.8, "goal_free_fraction": 0.7, "free_ms": 1.0,
        "nc_satisfied": nc, "nc_ms": 0.4, "nc_start_fraction": 0.3 if nc else 0.0,
        "window_length_deg": 100.0 if nc else None, "surface_status": "certified" if surface else "no_surface",
        "surface_found": surface, "surface_window_length_deg": 90.0 if surface else None, "surface_ms": 5.0,
        "surface_total_ms": 8.0 + count, "surface_timed_out": False, "surface_linear_evaluations": 120,
        "surface_quadratic_evaluations": 30 * index, "surface_between_evaluations": 10,
        "surface_needed_quadratic": surface and index == 1, "pk_status": "certified" if pk else "no_tolerant_path",
        "pk_found": pk, "pk_failure": None if pk else ("blocked", "intolerant", "disconnected")[index % 3],
        "pk_ms": 50.0 + count, "pk_path_points": 15, "pk_alternate_steps": 20000,
        "rrt_status": "unprotected" if rrt else "no_path", "rrt_found": rrt, "rrt_ms": 20.0,
        "rrt_injections": 20 if rrt else 0, "rrt_recovered": 15 if rrt else 0, "rrt_survived": False if rrt else None,
        "rrt_injection_ms": 60.0, "total_ms": 200.0, "cpu_ms": 150.0, "surface_cpu_ms": 7.0, "pk_cpu_ms": 40.0,
        "rrtconnect_cpu_ms": 30.0,
        "scenario": {"name": f"fixture-{count}-{index}"}, "steps": {"pk": {"pk_found": pk}},
    } | ({} if not grid else {
        # the grid certifies what the others do and, in index 2 scenarios, proves the rest infeasible
        "grid_status": "certified" if surface or pk else "infeasible" if index == 2 else "undecided",
        "grid_found": surface or pk, "grid_infeasible": not (surface or pk) and index == 2,
        "grid_undecided": not (surface or pk) and index != 2, "grid_ms": 400.0 + count, "grid_cpu_ms": 380.0})


@pytest.fixture
def fixture_db(tmp_path):
    db = tmp_path / "fixture.db"
    store = StudyStore(db, StudySpec(counts=(0, 10, 20), per_count=3, seed=5).identity())
    rng = np.random.default_rng(0)
    for c in (0, 10, 20):
        for k in range(3):
            store.add(_fixture_record(c, k, rng))
    store.close()
    return db


def test_report_from_a_fixture_database_has_every_table_and_plot(fixture_db, tmp_path, capsys):
    from conftest import png_pixels, saturated_fraction

    out_dir = tmp_path / "report"
    assert main(["report", str(fixture_db), "--out", str(out_dir), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    md = Path(out["markdown"]).read_text()
    for title, cols in REPORT_TABLES:
        assert f"## {title}" in md
        for header, _, _ in cols:
            assert header in md
    for c in (0, 10, 20):
        assert md.count(f"\n| {c} | 3 |") == len(REPORT_TABLES)
    assert {Path(p).name for p in out["plots"]} == {"rates.png", "times.png", "times_max.png", "cpu_times.png"}
    for p in out["plots"]:
        data = Path(p).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
        # plot_study_curves: 6.4 x 4.2 in at 120 dpi, coloured curves over the obstacle counts.
        assert saturated_fraction(png_pixels(p, (768, 504))) > 1e-3, p
    summary = summarize(StudyStore(fixture_db).records())
    row = summary["per_count"]["10"]
    recs = StudyStore(fixture_db).records([10])
    assert row["surface_rate"] == pytest.approx(sum(r["surface_found"] for r in recs) / 3)
    assert row["grid_rate"] == pytest.approx(sum(r["grid_found"] for r in recs) / 3)
    assert row["grid_only"] == 0 and row["grid_missed"] == 0 and row["grid_contradicted"] == 0
    assert row["grid_infeasible_rate"] + row["grid_undecided_rate"] == pytest.approx(1 - row["grid_rate"])
    plans = [r for r in recs if r["rrt_found"]]
    assert row["rrtconnect_ft_rate"] == (0.0 if plans else None)


def test_report_leaves_out_the_tables_of_methods_the_study_did_not_run(tmp_path, capsys):
    db = tmp_path / "no_grid.db"
    store = StudyStore(db, StudySpec(counts=(0,), per_count=2, seed=5).identity())
    rng = np.random.default_rng(0)
    for k in range(2):
        store.add(_fixture_record(0, k, rng, grid=False))
    store.close()
    assert main(["report", str(db), "--out", str(tmp_path / "r"), "--json"]) == 0
    md = Path(json.loads(capsys.readouterr().out)["markdown"]).read_text()
    assert "## Recoverability grid" not in md and "## Failure surface" in md


def test_grid_in_a_study_scenario_records_its_outcome_beside_the_others():
    identity = StudySpec(counts=(4,), per_count=1, seed=11, methods=("surface", "pk", "grid")).identity()
    from ft_ompl.study import run_scenario

    rec = run_scenario(identity, 4, 0)
    assert rec["grid_status"] in ("certified", "infeasible", "undecided")
    assert rec["grid_found"] == (rec["grid_status"] == "certified") and rec["grid_cpu_ms"] > 0
    if rec["grid_infeasible"]:  # a proof: no other method may certify it
        assert not rec["surface_found"] and not rec["pk_found"]
    assert set(rec["steps"]["grid"]) >= {"grid_status", "grid_ms", "grid_attempts"}


def test_report_of_a_missing_database_is_an_input_error(tmp_path, capsys):
    assert main(["report", str(tmp_path / "none.db"), "--out", str(tmp_path / "r")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_cpu_time_termination_condition():
    from ft_ompl.ompl_bridge.planners import termination_condition

    ptc = termination_condition(0.02, "cpu")
    assert not ptc()
    t0 = time.process_time()
    while time.process_time() - t0 < 0.03:
        pass
    assert ptc()
    with pytest.raises(ValueError):
        termination_condition(1.0, "sundial")


def test_one_setup_serves_every_study_method_in_turn():
    from ft_ompl.robot.kinematics import task_errors_batch
    from ft_ompl.ompl_bridge.setup import scenario_setup
    from ft_ompl.methods.run import run_method

    sc = study_scenario(11, 4, 1)
    ctx = scenario_setup(sc)
    runs = {m: run_method(sc, ctx, m, 2.0, clock="cpu") for m in ("surface", "pk", "rrtconnect")}
    assert runs["rrtconnect"].method == "rrtconnect" and runs["rrtconnect"].path is not None
    # Both certifying methods solve this scenario, so each leaves a solution in the shared setup.
    assert runs["surface"].status.value == "certified" and runs["pk"].status.value == "certified"
    for method, run in runs.items():  # every path goes from the start manifold to the goal manifold
        assert task_errors_batch(sc.robot, run.path[:1], sc.start)[0] < 1e-6, method
        assert task_errors_batch(sc.robot, run.path[-1:], sc.goal)[0] < 1e-6, method
    # The RRTConnect path is its own, not a previous method's solution left in the setup.
    for other in ("surface", "pk"):
        assert runs["rrtconnect"].path.shape != runs[other].path.shape or \
            not np.allclose(runs["rrtconnect"].path, runs[other].path)
    assert runs["rrtconnect"].status.value == "unprotected"



# Run in a fresh interpreter: numba's dispatchers list the specialisations compiled or loaded
# from its cache in this process, so earlier tests cannot have done the warm-up's work.
_NEW_SPECIALISATIONS = """
import json
from numba.core.registry import CPUDispatcher
from ft_ompl import study
from ft_ompl.kernels import chain as chain_kernels, collision as collision_kernels
from ft_ompl.robot import planar3r

kernels = [k for mod in (chain_kernels, collision_kernels, planar3r) for k in vars(mod).values()
           if isinstance(k, CPUDispatcher)]
identity = study.StudySpec(counts=(0, 12), per_count=8, seed=3).identity()
study.warm_up(identity)
before = {k.py_func.__name__: len(k.signatures) for k in kernels}
for count, index in ((0, 5), (12, 7), (20, 2)):
    study.run_scenario(identity, count, index)
print(json.dumps({k.py_func.__name__: len(k.signatures) - before[k.py_func.__name__] for k in kernels
                  if len(k.signatures) > before[k.py_func.__name__]}))
"""


def test_warm_up_compiles_every_kernel_a_recorded_scenario_needs():
    """Budgets are CPU time: a kernel compiled inside a recorded scenario would eat its budget.
    After a worker's warm-up, other scenarios (with and without obstacles) add no specialisation."""
    out = subprocess.run([sys.executable, "-c", _NEW_SPECIALISATIONS], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {}


def test_best_effort_in_a_study_records_the_tolerated_joints_and_both_coverages():
    from ft_ompl.study import run_scenario

    assert "best_effort" not in SPEC.identity()  # databases of studies without it still resume
    identity = StudySpec(counts=(4,), per_count=1, seed=11, methods=("surface",), best_effort=True,
                         injections=12).identity()
    rec = run_scenario(identity, 4, 2)  # no surface for all three joints; one for joints 1 and 3
    assert rec["surface_status"] == "no_surface" and rec["surface_partial"] and rec["free_start_and_goal"]
    tolerated = rec["surface_tolerated_joints"]
    left = sorted(set(rec["failure_prone"]) - set(tolerated))
    assert rec["failure_prone"] == [1, 2, 3] and rec["surface_tolerated"] == len(tolerated) == 2 and left == [2]
    assert sorted(int(j) for j in rec["surface_stated_coverage"]) == left
    assert sorted(int(j) for j in rec["surface_injected_coverage"]) == left
    assert all(0.0 <= x <= 1.0 for x in rec["surface_injected_coverage"].values())
    assert rec["surface_partial_verdict"] == "survived" and rec["surface_partial_survived"] is True
    assert rec["surface_best_effort_cpu_ms"] > 0
    assert len(tolerated) <= rec["nc_ceiling"] <= 3  # no plan tolerates more than the ceiling
    certified = run_scenario(identity, 4, 1)
    assert certified["surface_status"] == "certified" and certified["surface_tolerated_joints"] == [1, 2, 3]
    assert certified["nc_ceiling"] == 3
    assert not certified["surface_partial"] and certified["surface_stated_coverage"] == {}


def test_best_protection_takes_each_scenes_best_plan_and_rates_joints_over_free_scenes():
    from ft_ompl.study.summary import best_protection_row

    def rec(free, **tolerated):
        r = {"count": 0, "failure_prone": [1, 2, 3], "free_start_and_goal": free}
        for m, joints in tolerated.items():
            r |= {f"{m}_tolerated": len(joints), f"{m}_tolerated_joints": joints, f"{m}_best_effort_cpu_ms": 10.0}
        return r

    partial = rec(True, surface=[1, 3], lazy=[2]) | {"surface_stated_coverage": {"2": 0.5},
                                                     "surface_injected_coverage": {"2": 0.25},
                                                     "surface_partial_survived": True,
                                                     "surface_partial_verdict": "survived"}
    records = [rec(True, surface=[1, 2, 3]), partial, rec(True, surface=[3]), rec(False, surface=[])]
    assert best_protection_row(records)["all_but_one_possible_of_free"] is None  # no ceiling recorded
    for r, ceiling in zip(records, (3, 2, 1, 0)):
        r["nc_ceiling"] = ceiling
    row = best_protection_row(records)
    assert row["partial_rate"] == 0.5 and row["partial_tolerated_mean"] == 1.5 and row["free_scenes"] == 3
    assert row["all_but_one_rate_of_free"] == pytest.approx(2 / 3)
    assert row["all_but_one_possible_of_free"] == pytest.approx(2 / 3)  # ceilings 3 and 2 of the free 3, 2, 1
    assert row["joint_rates"] == {1: pytest.approx(2 / 3), 2: pytest.approx(1 / 3), 3: 1.0}
    assert (row["stated_coverage_mean"], row["injected_coverage_mean"], row["coverage_pairs"]) == (0.5, 0.25, 1)
    assert (row["partial_injected"], row["partial_survived"], row["partial_unconfirmed"], row["partial_failed"]) == (1, 1, 0, 0)
    assert row["best_effort_cpu_ms_median"] == 10.0  # per scene the sum of its methods' searches: 10, 20, 10, 10
    assert best_protection_row([{"count": 0, "surface_status": "certified"}]) == {}  # no best effort run


def test_the_study_command_prints_the_best_protection_per_count(tmp_path, capsys):
    db = tmp_path / "best.db"
    assert main(["study", "--obstacles", "4", "--per", "3", "--seed", "11", "--methods", "surface", "--best-effort",
                 "--injections", "6", "--db", str(db), "--workers", "0", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "best effort: obstacles  partial  free scenes  all but at most one (of free)  possible (NC)" in out
    row = out.split("possible (NC)\n")[1].split()
    assert row[0] == "4" and row[2] == "3" and row[3] == "100.0%"  # scene 2 is partial: joints 1 and 3
    assert row[4] == "100.0%"  # and possible on all three
    assert StudyStore(db).identity["best_effort"] is True
