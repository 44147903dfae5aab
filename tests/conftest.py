import numpy as np
import pytest

from ft_ompl.robots import CATALOG, catalog_robot


@pytest.fixture(scope="session")
def catalog():
    """Every catalog robot, built once per test session."""
    return {name: catalog_robot(name) for name in CATALOG}


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_configurations(robot, rng, count):
    """Uniform configurations inside the limits (±π for joints without limits)."""
    lo = np.where(robot.wraps, -np.pi, robot.limits[:, 0])
    hi = np.where(robot.wraps, np.pi, robot.limits[:, 1])
    return rng.uniform(lo, hi, (count, robot.n))


@pytest.fixture(scope="session")
def viz_plans(tmp_path_factory):
    """Plan files for the viewer tests, one per method, planned once per session.

    "surface" and "rrtconnect" are real plans of planar3r_scattered; "pk" is a Paredis–Khosla-like
    file built from the surface plan (no certificate, per-failure alternate trajectories taken from
    the certificate's recovery paths); "pa10" is a PA-10 plan file without a path (its status as
    such plans have, no_feasible_start, written directly: a path-less plan file); "pa10_plan" a real
    certified PA-10 plan."""
    import json
    from pathlib import Path

    from ft_ompl.plan import plan
    from ft_ompl.planfile import plan_to_json
    from ft_ompl.result import PlanResult, PlanStatus
    from ft_ompl.scenario import load_scenario

    scenarios = Path(__file__).parent.parent / "scenarios"
    out = tmp_path_factory.mktemp("viz_plans")
    sc = load_scenario(scenarios / "planar3r_scattered.toml")
    surface = plan(sc, "surface")
    rrt = plan(sc, "rrtconnect")
    assert surface.status is PlanStatus.CERTIFIED and rrt.path is not None
    files = {}
    for name, result in (("surface", surface), ("rrtconnect", rrt)):
        files[name] = out / f"{name}.json"
        files[name].write_text(json.dumps(plan_to_json(result)))
    pk = plan_to_json(surface)
    pk.update(method="pk", surface=None, window=None)
    pk.pop("box", None)
    alternates = []
    for k, (t, joint) in enumerate(((0.25, 0), (0.5, 1), (0.75, 2), (0.5, 0))):
        rec = surface.certificate.recover(t, joint)
        entry = {"joint": joint + 1, "path": rec.configurations.tolist()}
        entry.update({"t": t} if k % 2 == 0 else {"index": int(round(t * (len(surface.path) - 1)))})
        alternates.append(entry)
    pk["alternates"] = alternates
    files["pk"] = out / "pk.json"
    files["pk"].write_text(json.dumps(pk))
    pa10 = load_scenario(scenarios / "pa10_down.toml")
    files["pa10"] = out / "pa10.json"
    files["pa10"].write_text(json.dumps(plan_to_json(PlanResult(
        status=PlanStatus.NO_FEASIBLE_START, method="surface", scenario=pa10,
        reason="no free start configuration has every failure-prone hyperplane meeting a free goal arc"))))
    files["scenario"] = scenarios / "planar3r_corridor.toml"
    files["pa10_scenario"] = scenarios / "pa10_down.toml"
    pa10_plan = plan(pa10)
    assert pa10_plan.status is PlanStatus.CERTIFIED
    files["pa10_plan"] = out / "pa10_plan.json"
    files["pa10_plan"].write_text(json.dumps(plan_to_json(pa10_plan)))
    return {"files": files, "surface": surface, "rrtconnect": rrt}
