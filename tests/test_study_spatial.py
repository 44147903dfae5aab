"""The spatial study (docs/design.md §16): seeded table-top scenes, the runner on them, the
per-robot report."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from ft_ompl.cli import main
from ft_ompl.checking.collision import Box, CollisionChecker, Sphere
from ft_ompl.robot.kinematics import Kinematics
from ft_ompl.scenario.definition import scenario_from_dict
from ft_ompl.study import SPATIAL_TABLES, StudyMismatch, StudySpec, StudyStore, run_study, study_scenario, summarize
from ft_ompl.study.spatial import SPATIAL_ROBOTS, _geometry, _touches_base, spatial_scenario

# docs/design.md §16 in metres
TABLE_DEPTH, TABLE_WIDTH, TABLE_NEAR_EDGE, MIN_SEPARATION = 1.2, 1.6, 0.2, 0.3

ROOT = Path(__file__).parent.parent


def _base_robot(robot):
    """The robot reduced to the capsules that obstacles must not touch at q = 0 (the base column
    and the next two links), without self-collision."""
    return dataclasses.replace(robot, capsules=robot.capsules[:3], self_collision_pairs=())


def fcl_gap(robot, obstacles, q) -> float:
    """python-fcl, independently of the compiled kernels: 0 when a capsule of the robot at q
    touches an obstacle, else their smallest distance. (Not fcl's signed distance: its EPA
    does not always terminate on penetrating capsule-box pairs.)"""
    import fcl

    from ft_ompl.checking.collision import _fcl_obstacle, _FclRobot
    from ft_ompl.robot.kinematics import capsule_segments_batch

    links = _FclRobot(robot)
    links.place(capsule_segments_batch(robot, np.asarray(q, dtype=float)[None])[0])
    gap = np.inf
    for obs in obstacles:
        o = _fcl_obstacle(obs, False)
        for link in links.objects:
            if fcl.collide(link, o, fcl.CollisionRequest(), fcl.CollisionResult()):
                return 0.0
            gap = min(gap, fcl.distance(link, o, fcl.DistanceRequest(), fcl.DistanceResult()))
    return max(float(gap), 0.0)  # fcl's unsigned distance is -1 for shapes it finds overlapping


def check_scene(scene, count: int, name: str) -> None:
    """A scene is drawn with its robot's fixed drawing model (`SpatialRobot.scene_table`): its
    obstacles clear the base and its witnesses are free for that model."""
    sc = scene.scenario
    robot = _geometry(name).robot
    table, *obstacles = sc.obstacles
    assert len(obstacles) == count and isinstance(table, Box)
    assert table.center[2] + table.size[2] / 2 == pytest.approx(0.0, abs=1e-12)  # its top at the base plane
    assert table.center[0] - table.size[0] / 2 == pytest.approx(TABLE_NEAR_EDGE)
    assert table.size[:2] == (TABLE_DEPTH, TABLE_WIDTH)
    for obs in obstacles:
        assert isinstance(obs, (Sphere, Box))
        assert TABLE_NEAR_EDGE <= obs.center[0] <= TABLE_NEAR_EDGE + TABLE_DEPTH and abs(obs.center[1]) <= TABLE_WIDTH / 2
        assert 0.0 <= obs.center[2]
        if isinstance(obs, Sphere):
            assert 0.04 <= obs.radius <= 0.12
        else:
            assert all(0.05 <= s <= 0.25 for s in obs.size)
            rot = np.array(obs.rotation)
            assert rot[2, 2] == pytest.approx(1.0)  # a yaw only
        assert fcl_gap(_base_robot(robot), [obs], np.zeros(robot.n)) > 0, obs
    kin = Kinematics(robot)
    full = CollisionChecker(robot, sc.obstacles)
    shoulder = robot.chain_points_at(np.zeros(robot.n))[2]
    reach = np.linalg.norm(np.diff(robot.chain_points_at(np.zeros(robot.n))[2:], axis=0), axis=1).sum()
    for q, target in ((scene.start_q, sc.start), (scene.goal_q, sc.goal)):
        tip = kin.task_point(q)  # pinocchio, not the IK's own kernel
        assert np.abs(tip.position - target.position).max() < 1e-6
        assert np.abs(tip.rotation - target.rotation).max() < 1e-6
        assert np.allclose(target.rotation[:, 2], [0, 0, -1], atol=1e-12)  # the tool points down
        p = target.position
        assert TABLE_NEAR_EDGE <= p[0] <= TABLE_NEAR_EDGE + TABLE_DEPTH and abs(p[1]) <= TABLE_WIDTH / 2
        assert 0.05 <= p[2] <= 0.4 and np.linalg.norm(p - shoulder) <= 0.9 * reach
        assert robot.within_limits(q)
        assert full.is_free(q) and fcl_gap(robot, sc.obstacles, q) > 0  # the table and every obstacle
    assert np.linalg.norm(sc.start.position - sc.goal.position) >= MIN_SEPARATION


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robot=st.sampled_from(sorted(SPATIAL_ROBOTS)), seed=st.integers(0, 2**31), count=st.sampled_from([0, 2, 6, 10]),
       index=st.integers(0, 10_000))
@example(robot="panda", seed=0, count=2, index=0)  # batched IK "converges" to a tip turned by pi here
@example(robot="panda", seed=0, count=4, index=3)
def test_generated_scenes_are_valid(robot, seed, count, index):
    check_scene(spatial_scenario(robot, seed, count, index), count, robot)


@settings(max_examples=60, deadline=None)
@given(robot=st.sampled_from(sorted(SPATIAL_ROBOTS)), x=st.floats(-0.4, 0.4), y=st.floats(-0.4, 0.4),
       z=st.floats(-0.1, 1.4), box=st.booleans(), size=st.floats(0.04, 0.25), yaw=st.floats(-np.pi, np.pi))
def test_the_base_rejection_agrees_with_fcl(robot, x, y, z, box, size, yaw):
    """Obstacles near the arm's column: rejected exactly when python-fcl finds them touching the
    base column or the next two link capsules at q = 0 (the scenes' obstacles rarely come this
    close: the table starts 0.2 m in front of the base)."""
    geo = _geometry(robot)
    c, s_ = np.cos(yaw), np.sin(yaw)
    obs = (Box(center=(x, y, z), size=(size, 0.8 * size, 1.2 * size), rotation=((c, -s_, 0.0), (s_, c, 0.0), (0.0, 0.0, 1.0)))
           if box else Sphere(center=(x, y, z), radius=size / 2))
    gap = fcl_gap(_base_robot(geo.robot), [obs], np.zeros(geo.robot.n))
    kernel = CollisionChecker(_base_robot(geo.robot), [obs]).clearance_batch(np.zeros(geo.robot.n))[0]
    if abs(kernel) > 1e-6 and not 0 < gap < 1e-6:  # the two agree to rounding, so not at contact
        assert _touches_base(geo, obs) == (gap == 0)


def test_a_scene_rebuilds_from_its_source():
    scene = spatial_scenario("panda", 4, 6, 2)
    again = scenario_from_dict(json.loads(json.dumps(scene.scenario.source)))
    assert again.obstacles == scene.scenario.obstacles
    for a, b in ((again.start, scene.scenario.start), (again.goal, scene.scenario.goal)):
        assert np.array_equal(a.position, b.position) and np.array_equal(a.rotation, b.rotation)
    assert study_scenario(4, 6, 2, robot="panda", time_limit=5.0).source["obstacles"] == scene.scenario.source["obstacles"]


def test_scenes_depend_on_robot_count_index_and_seed():
    a = spatial_scenario("iiwa", 1, 4, 0).scenario.source
    assert spatial_scenario("iiwa", 1, 4, 0).scenario.source == a
    for other in (spatial_scenario("iiwa", 1, 4, 1), spatial_scenario("iiwa", 2, 4, 0), spatial_scenario("pa10", 1, 4, 0)):
        assert other.scenario.source["task"] != a["task"]


_FRESH = """
import json, sys
import numpy as np
from ft_ompl.study.spatial import spatial_scenario
out = {}
for robot, c, k in reversed(json.loads(sys.argv[1])):  # another order than the parent's
    s = spatial_scenario(robot, 7, c, k)
    out[f"{robot}-{c}-{k}"] = [s.scenario.source, s.start_q.tolist(), s.goal_q.tolist()]
print(json.dumps(out))
"""


def test_same_seed_same_scene_in_a_fresh_process():
    cases = [("pa10", 2, 3), ("panda", 8, 0), ("iiwa", 10, 5)]
    here = {}
    for robot, c, k in cases:
        s = spatial_scenario(robot, 7, c, k)
        here[f"{robot}-{c}-{k}"] = [s.scenario.source, s.start_q.tolist(), s.goal_q.tolist()]
    out = subprocess.run([sys.executable, "-c", _FRESH, json.dumps(cases)], capture_output=True, text=True, timeout=120,
                         cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == json.loads(json.dumps(here))


def test_identity_of_a_planar_study_is_unchanged_and_spatial_ones_name_their_robot():
    planar = StudySpec(counts=(0,), per_count=1, seed=1).identity()
    assert "robot" not in planar and "lazy_time_limit" not in planar and "grid_time_limit" not in planar
    spatial = StudySpec(counts=(0,), per_count=1, seed=1, robot="panda").identity()
    assert spatial["robot"] == "panda" and {k: v for k, v in spatial.items() if k != "robot"} == planar
    assert StudySpec(counts=(0,), per_count=1, seed=1, methods=("lazy",)).identity()["lazy_time_limit"] == 2.5


def test_the_grid_is_refused_for_spatial_robots(tmp_path, capsys):
    with pytest.raises(ValueError, match="planar only"):
        StudySpec(counts=(0,), per_count=1, seed=1, robot="iiwa", methods=("surface", "grid"))
    assert main(["study", "--robot", "iiwa", "--obstacles", "0", "--per", "1", "--methods", "grid",
                 "--db", str(tmp_path / "g.db")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "planar only" in err


def _record(count, index, found: dict, cpu: dict) -> dict:
    rec = {"count": count, "index": index, "robot": "pa10", "obstacles": count, "scenario": {}, "steps": {},
           "rrt_found": True, "rrt_survived": index % 2 == 0, "rrt_injections": 20, "rrt_recovered": 18}
    rec |= {f"{m}_found": v for m, v in found.items()}
    rec |= {k: v for k, v in cpu.items()}
    return rec


def test_summary_counts_the_only_method_that_certifies_and_cpu_quantiles():
    recs = [
        _record(2, 0, {"surface": True, "pk": False, "lazy": False}, {"surface_cpu_ms": 10.0, "cpu_ms": 100.0}),
        _record(2, 1, {"surface": True, "pk": True, "lazy": False}, {"surface_cpu_ms": 20.0, "cpu_ms": 300.0}),
        _record(2, 2, {"surface": False, "pk": False, "lazy": True}, {"surface_cpu_ms": 30.0, "cpu_ms": 200.0}),
        _record(2, 3, {"surface": False, "pk": False, "lazy": False}, {"surface_cpu_ms": 40.0, "cpu_ms": 400.0}),
        _record(2, 4, {"surface": False, "pk": False, "lazy": False}, {"surface_cpu_ms": 50.0, "cpu_ms": 500.0}),
    ]
    row = summarize(recs)["per_count"]["2"]
    assert (row["sole_surface"], row["sole_pk"], row["sole_lazy"], row["none_certified"]) == (1, 0, 1, 2)
    assert row["none_certified_rrt_survived"] == 1  # index 4 (even) survived, index 3 did not
    assert row["lazy_rate"] == pytest.approx(0.2) and row["any_certified_rate"] == pytest.approx(0.6)
    assert row["surface_cpu_ms_median"] == 30.0 and row["scenario_cpu_ms_median"] == 300.0
    assert row["surface_cpu_ms_p90"] == pytest.approx(46.0)
    assert row["sole_grid"] is None  # not run


def test_a_method_without_its_own_recorder_is_recorded_generically():
    from types import SimpleNamespace

    from ft_ompl.study.runners import _record_generic, method_budget

    res = SimpleNamespace(status=SimpleNamespace(value="certified"), reason="", timings_ms={"total": 12.5},
                          stats={"checked_states": 40, "recovery_paths": [[1, 2]], "pk_failure": None,
                                 "lazy_candidates": 3})
    rec, steps = {}, {}
    _record_generic("lazy")(rec, steps, res, None, None, {}, 0)
    assert rec == {"lazy_status": "certified", "lazy_found": True, "lazy_ms": 12.5, "lazy_timed_out": False,
                   "lazy_checked_states": 40, "lazy_pk_failure": None, "lazy_candidates": 3}
    assert steps["lazy"] == rec
    identity = StudySpec(counts=(0,), per_count=1, seed=1, methods=("lazy", "pk"), lazy_time_limit=1.25).identity()
    assert method_budget(identity, "lazy") == 1.25 and method_budget(identity, "surface") == identity["time_limit"]


# Without PK: its CPU budget is not enforced (1.3-1.7 s of CPU a scene at a 0.3 s budget).
SPEC = StudySpec(counts=(0, 2), per_count=1, seed=5, robot="iiwa", methods=("surface", "rrtconnect"),
                 time_limit=0.5, pk_time_limit=0.3, injections=3, injection_time_limit=0.02)


def test_a_tiny_spatial_study_resumes_after_an_interruption_and_reports(tmp_path, monkeypatch, capsys):
    from ft_ompl.study import runners

    db = tmp_path / "iiwa.db"
    real, calls = runners.run_scenario, []

    def interrupted(identity, count, index):
        calls.append((count, index))
        if len(calls) == 2:  # the first scene recorded, then Ctrl-C
            raise KeyboardInterrupt
        return real(identity, count, index)

    monkeypatch.setattr(runners, "_WARM", {"done": True})  # the warm-up's scenes would double the test's time
    monkeypatch.setattr(runners, "run_scenario", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_study(SPEC, db, workers=0, progress=False)
    assert len(StudyStore(db).records()) == 1
    monkeypatch.setattr(runners, "run_scenario", real)
    summary = run_study(SPEC, db, workers=0, progress=False)
    assert summary["ran"] == 1 and summary["errors"] == 0 and summary["scenarios"] == 2
    records = StudyStore(db).records()
    assert [(r["count"], r["index"]) for r in records] == [(0, 0), (2, 0)]
    for rec in records:  # a stored record reproduces its scene, and its witnesses reach the poses
        assert rec["robot"] == "iiwa" and rec["obstacles"] == rec["count"]
        assert {"surface_status", "rrt_status", "surface_cpu_ms", "rrtconnect_cpu_ms", "setup_cpu_ms"} <= set(rec)
        stored = json.loads(StudyStore(db).db.execute("SELECT scenario FROM scenarios WHERE obstacle_count = ?",
                                                      (rec["count"],)).fetchone()[0])
        sc = scenario_from_dict(stored)
        kin = Kinematics(sc.robot)
        assert np.abs(kin.task_point(np.radians(rec["start_witness_deg"])).position - sc.start.position).max() < 1e-6
        assert stored["obstacles"] == study_scenario(5, rec["count"], 0, robot="iiwa").source["obstacles"]
    with pytest.raises(StudyMismatch):  # another robot is another study
        StudyStore(db, dataclasses.replace(SPEC, robot="panda").identity())
    out_dir = tmp_path / "report"
    assert main(["report", str(db), "--out", str(out_dir), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    md = Path(out["markdown"]).read_text()
    assert md.startswith("# Spatial study, iiwa") and out["robot"] == "iiwa"
    for title, cols in SPATIAL_TABLES:  # every table but best protection (not run)
        assert (f"## {title}" in md) == (not title.startswith("Best protection"))
    sole = md.split("## The only method that certifies\n\n")[1].split("\n")[0]
    assert sole == "| obstacles | n | surface only | none | none, RRTConnect plan survived |"  # only methods run
    assert md.count("\n| 0 | 1 |") == md.count("\n| 2 | 1 |") >= len(SPATIAL_TABLES) - 1
    assert "lazy recoverability" not in md.split("\n")[2]  # not run: its budget is not stated
    budgets = next(line for line in md.split("\n") if line.startswith("**Budgets**"))
    assert "surface " in budgets and "RRTConnect " in budgets  # the budgets of the methods run
    assert "Paredis-Khosla" not in budgets and "lazy" not in budgets
    assert {Path(p).name for p in out["plots"]} >= {"rates.png", "cpu_medians.png", "sole.png"}


def test_a_report_of_several_robots_puts_their_certified_rates_side_by_side(tmp_path, capsys):
    dbs = []
    for robot, rate in (("pa10", 2), ("panda", 0)):  # scenes certified by the surface method, of 4 per count
        db = tmp_path / f"{robot}.db"
        store = StudyStore(db, StudySpec(counts=(0, 2), per_count=4, seed=1, robot=robot).identity())
        for c in (0, 2):
            for k in range(4):
                store.add(_record(c, k, {"surface": k < rate, "pk": False}, {"surface_cpu_ms": 5.0, "cpu_ms": 50.0}))
        store.close()
        dbs.append(str(db))
    assert main(["report", *dbs, "--out", str(tmp_path / "r"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    md = Path(out["markdown"]).read_text()
    assert "## [pa10](pa10/report.md)" in md and "## [panda](panda/report.md)" in md
    pa10, panda = md.split("## [panda]")
    assert "| 2 | 4 | 50.0% | 0.0% | 50.0% |" in pa10 and "| 2 | 4 | 0.0% | 0.0% | 0.0% |" in panda
    assert Path(out["reports"]["panda"]).read_text().startswith("# Spatial study, panda")


def test_every_geometry_plans_the_same_scenes():
    """The drawing model is fixed: a Panda scene with its enclosing capsules and with the thin
    chain capsules has the same obstacles and task; only the planning robot's geometry differs."""
    urdf, thin = spatial_scenario("panda", 3, 6, 1), spatial_scenario("panda", 3, 6, 1, geometry="capsules")
    assert urdf.scenario.obstacles == thin.scenario.obstacles
    assert np.array_equal(urdf.scenario.start.position, thin.scenario.start.position)
    assert urdf.scenario.robot.geometry == "urdf" and thin.scenario.robot.geometry == "capsules"
    assert scenario_from_dict(json.loads(json.dumps(thin.scenario.source))).robot.geometry == "capsules"


def test_task_kinds_plan_the_same_scenes():
    pose = spatial_scenario("iiwa", 0, 3, 1).scenario
    axis = spatial_scenario("iiwa", 0, 3, 1, task="axis").scenario
    position = spatial_scenario("iiwa", 0, 3, 1, task="position").scenario
    assert axis.source["obstacles"] == pose.source["obstacles"] == position.source["obstacles"]
    for which in ("start", "goal"):
        assert axis.source["task"][which]["position"] == pose.source["task"][which]["position"]
        assert axis.source["task"][which]["axis"] == [0.0, 0.0, -1.0]
        assert set(position.source["task"][which]) == {"position"}
    assert (pose.robot.r, axis.robot.r, position.robot.r) == (1, 2, 4)
    with pytest.raises(ValueError, match="task"):
        StudySpec(counts=(0,), per_count=1, seed=0, task="axis")  # the planar study's task is a point
    assert "task" not in StudySpec(counts=(0,), per_count=1, seed=0, robot="iiwa").identity()
    assert StudySpec(counts=(0,), per_count=1, seed=0, robot="iiwa", task="axis").identity()["task"] == "axis"


def test_an_axis_study_runs_lazy_skips_the_r1_methods_and_reports_task_kinds_side_by_side(tmp_path):
    from ft_ompl.study.report import write_reports
    from ft_ompl.study.runners import run_scenario

    dbs = []
    for task in ("pose", "axis"):
        spec = StudySpec(counts=(0,), per_count=1, seed=0, methods=("surface", "lazy"), robot="iiwa", task=task)
        rec = run_scenario(spec.identity(), 0, 0)
        assert rec["task"] == task and "lazy_status" in rec and "nc_satisfied" in rec
        if task == "axis":
            assert "use --method lazy" in rec["surface_refused"] and "surface_status" not in rec
            assert rec["start_manifolds"] >= 1 and rec["start_length_deg"] is None  # components of a sampled set
        else:
            assert "surface_status" in rec and "surface_refused" not in rec
        dbs.append(tmp_path / f"{task}.db")
        store = StudyStore(dbs[-1], spec.identity())
        store.add(rec)
        store.close()
    out = write_reports(dbs, tmp_path / "report")
    text = Path(out["markdown"]).read_text()
    assert "Task kinds side by side" in text and "| iiwa | pose | 1 |" in text and "| iiwa | axis | 1 |" in text
    assert set(out["task_kinds"]) == {"iiwa", "iiwa-axis"}
    assert "axis (the same poses' positions" in Path(out["reports"]["iiwa-axis"]).read_text()


def test_a_best_effort_study_reports_partial_plans_per_joint_and_beside_the_other_task_kind(tmp_path):
    from ft_ompl.study.report import write_reports

    dbs = []
    for task, joints in (("pose", [1, 2, 3, 5, 6, 7]), ("axis", [1, 2, 3, 4, 5, 6, 7])):
        spec = StudySpec(counts=(0,), per_count=2, seed=0, methods=("surface", "lazy"), robot="iiwa", task=task,
                         best_effort=True)
        dbs.append(tmp_path / f"{task}.db")
        store = StudyStore(dbs[-1], spec.identity())
        for k in range(2):
            rec = _record(0, k, {"lazy": len(joints) == 7}, {"cpu_ms": 100.0}) | {
                "robot": "iiwa", "task": task, "failure_prone": list(range(1, 8)), "free_start_and_goal": True,
                "lazy_tolerated": len(joints), "lazy_tolerated_joints": joints, "lazy_best_effort_cpu_ms": 40.0}
            if task == "pose":  # the pose records have the ceiling: joint 4 never tolerable
                rec["nc_ceiling"] = 6
            if len(joints) < 7:
                rec |= {"lazy_stated_coverage": {"4": 0.3}, "lazy_injected_coverage": {"4": 0.2},
                        "lazy_partial_survived": True, "lazy_partial_verdict": "survived"}
            store.add(rec)
        store.close()
    out = write_reports(dbs, tmp_path / "report")
    text = Path(out["markdown"]).read_text()
    assert "## Best protection" in text
    assert "| iiwa | pose | 2 | 0.0 % / 100.0 % | 100.0 % (100.0 %) | 6.0 | 1: 100, 2: 100, 3: 100, 4: 0, 5: 100" in text
    assert "30.0 % / 20.0 % | 2 / 0 / 0 of 2 | 40 |" in text
    assert "| iiwa | axis | 2 | 100.0 % / 0.0 % | 100.0 % (–) | – |" in text
    pose = Path(out["reports"]["iiwa"]).read_text()
    assert "## Best protection" in pose and "## Tolerance per joint" in pose
    assert "| tolerated | 100.0% | 100.0% | 100.0% | 0.0% | 100.0% | 100.0% | 100.0% |" in pose
