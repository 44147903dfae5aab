"""The entry kernels compiled ahead of time at install (`ft_ompl.kernels.ahead_of_time`): the
install built them, the bundled scenarios' calls all run them, they give the JIT's bits, and a
stale or switched-off module, or other argument types, fall back to the numba dispatcher."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ft_ompl.kernels import ahead_of_time, entries
from ft_ompl.kernels import chain as chain_kernels
from ft_ompl.kernels import collision as collision_kernels
from ft_ompl.methods.run import plan
from ft_ompl.plans.validator import make_validator
from ft_ompl.scenario.definition import load_scenario
from ft_ompl.selfmotion.manifolds import _Tracer, discover_seeds

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
ENTRIES = {name: getattr(entries, name) for name in entries.__all__}

built = pytest.mark.skipif(os.environ.get(ahead_of_time.SWITCH) == "0", reason="FT_OMPL_AOT=0: built without them")


@built
def test_the_install_built_the_entry_kernels_from_this_code():
    assert ahead_of_time.compiled_module() is not None, ahead_of_time.status()
    assert ahead_of_time.compiled_module().built_from() == ahead_of_time.source_digest()
    assert set(ENTRIES) == {k.rpartition(".")[2] for k in ahead_of_time.SIGNATURES}


@built
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_bundled_scenario_checks_and_traces_with_compiled_code(path):
    """The collision kernels at this scenario's obstacle kinds, and its tracer, have
    ahead-of-time code (else a first run compiles them)."""
    sc = load_scenario(path)
    checker = make_validator(sc).checker
    q = np.zeros((2, sc.robot.n))
    assert entries.states_clearance.resolves_compiled(q, True, *checker._kernel)
    assert entries.states_link_clearance.resolves_compiled(q, *checker._kernel)
    assert entries.paths_free.resolves_compiled(q[None], np.arange(2), *checker._kernel)
    if sc.robot.r == 1 and not sc.robot.is_planar:
        tracer = _Tracer(sc.robot, sc.start, 0.05)
        assert entries.initial_tangent.resolves_compiled(q[0], *tracer.args)
        assert entries.trace_run.resolves_compiled(q[0], q[0], tracer.step, tracer.max_samples, tracer.wraps,
                                                   tracer.lo, tracer.hi, *tracer.args, np.empty((3, sc.robot.n)))
    if sc.robot.r >= 2:  # the set sampler's thinning
        pairs = np.zeros(3, dtype=np.int64)
        assert entries.greedy_keep.resolves_compiled(pairs, pairs, 3)


_PLAN_AND_REPORT = """
import json, sys
from ft_ompl.kernels import entries
from ft_ompl.kernels.cache import CompileClock
from ft_ompl.methods.run import plan
from ft_ompl.scenario.definition import load_scenario
with CompileClock() as clock:
    statuses = [plan(load_scenario(f)).status.value for f in sys.argv[1:]]
jit = sorted(e.kernel for e in map(entries.__dict__.get, entries.__all__)
             if any(fn is e.jit for fn in e._by_fingerprint.values()))
print(json.dumps({"statuses": statuses, "jit": jit, "compiled": sorted(k for k in clock.kernels if k.startswith("ft_ompl.kernels"))}))
"""


@built
def test_a_first_run_on_an_empty_cache_compiles_none_of_the_entry_kernels(tmp_path):
    """Planning two planar scenarios (one of r = 2, whose sets are sampled) and two spatial ones
    (one with a tool's capsules) in a fresh interpreter on an empty numba cache: every entry call
    ran ahead-of-time code, and nothing of the tracer, forward kinematics, thinning or collision
    kernels was compiled."""
    names = ("planar3r_corridor", "planar4r_reach", "iiwa_pick_place", "ur5_angled_tool")
    files = [str(ROOT / "scenarios" / f"{name}.toml") for name in names]
    env = {k: v for k, v in os.environ.items() if k not in ("FT_OMPL_CACHE_DIR", ahead_of_time.SWITCH)}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    out = subprocess.run([sys.executable, "-c", _PLAN_AND_REPORT, *files], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["statuses"] == ["certified"] * 4, got
    assert got["jit"] == [], got
    assert got["compiled"] == [], got


def _iiwa():
    return load_scenario(ROOT / "scenarios" / "iiwa_pick_place.toml")


@built
def test_compiled_and_jit_kernels_give_the_same_bits():
    rng = np.random.default_rng(3)
    for path in (ROOT / "scenarios" / "planar3r_corridor.toml", ROOT / "scenarios" / "ur5_angled_tool.toml",
                 ROOT / "scenarios" / "iiwa_pick_place.toml"):
        sc = load_scenario(path)
        robot, checker = sc.robot, make_validator(sc).checker
        lo, hi = np.clip(robot.limits[:, 0], -np.pi, np.pi), np.clip(robot.limits[:, 1], -np.pi, np.pi)
        q = rng.uniform(lo, hi, (300, robot.n))
        for entry, args in ((entries.states_clearance, (q, False, *checker._kernel)),
                            (entries.states_link_clearance, (q, *checker._kernel)),
                            (entries.paths_free, (q.reshape(30, 10, robot.n), np.arange(10), *checker._kernel))):
            assert entry.resolves_compiled(*args)
            a, b = entry(*args), entry.jit(*args)
            for x, y in zip(a if isinstance(a, tuple) else (a,), b if isinstance(b, tuple) else (b,)):
                assert np.array_equal(x, y), entry.kernel
    sc = _iiwa()
    tracer = _Tracer(sc.robot, sc.start, 0.02)
    for q0 in discover_seeds(sc.robot, sc.start, count=4, rng=np.random.default_rng(0)):
        t0, ok = entries.initial_tangent(np.ascontiguousarray(q0), *tracer.args)
        assert ok and np.array_equal(t0, chain_kernels.initial_tangent(np.ascontiguousarray(q0), *tracer.args)[0])
        args = (np.ascontiguousarray(q0), t0, tracer.step, tracer.max_samples, tracer.wraps, tracer.lo, tracer.hi, *tracer.args)
        out_a, out_j = np.empty((tracer.max_samples, sc.robot.n)), np.empty((tracer.max_samples, sc.robot.n))
        (na, ra), (nj, rj) = entries.trace_run(*args, out_a), chain_kernels.trace_run(*args, out_j)
        assert (na, ra) == (nj, rj) and na > 10 and np.array_equal(out_a[:na], out_j[:nj])
    frames = (np.ascontiguousarray(q[:, :sc.robot.n] * 0 + 0.3), *(getattr(sc.robot.kernel_data, k) for k in
              ("rot", "trans", "axes", "tip_rot", "tip_trans")))
    for x, y in zip(entries.chain_frames_batch(*frames), entries.chain_frames_batch.jit(*frames)):
        assert np.array_equal(x, y)


def test_other_argument_types_fall_back_to_the_dispatcher():
    points = np.asfortranarray(np.random.default_rng(0).normal(size=(5, 3)))  # not C-contiguous
    polyline = np.ascontiguousarray(points[:3])
    wraps = np.zeros(3, dtype=bool)
    assert not entries.near_polyline.resolves_compiled(points, polyline, wraps, 0.1)
    assert np.array_equal(entries.near_polyline(points, polyline, wraps, 0.1),
                          chain_kernels.near_polyline(points, polyline, wraps, 0.1))
    assert entries.near_polyline(points, polyline, wraps, 0.1)[:3].all()


def test_a_stale_or_switched_off_module_is_not_used(monkeypatch):
    monkeypatch.setattr(ahead_of_time, "_module", None)
    monkeypatch.setattr(ahead_of_time, "source_digest", lambda: -1)  # the kernels edited since the build
    if ahead_of_time.compiled_module() is None:
        assert "not built" in ahead_of_time.status() or "other kernel sources" in ahead_of_time.status()
    else:
        pytest.fail("a module built from other sources was used")
    entry = ahead_of_time.Entry("collision.states_clearance")
    sc = load_scenario(ROOT / "scenarios" / "planar3r_corridor.toml")
    kernel = make_validator(sc).checker._kernel
    assert not entry.resolves_compiled(np.zeros((1, 3)), True, *kernel)
    monkeypatch.setattr(ahead_of_time, "_module", None)
    monkeypatch.setenv(ahead_of_time.SWITCH, "0")
    assert ahead_of_time.compiled_module() is None and "FT_OMPL_AOT=0" in ahead_of_time.status()
    assert collision_kernels.states_clearance is entry.jit


def test_the_signatures_are_the_kernels_parameters():
    """Each signature has one type per parameter of its kernel (a parameter added to a kernel
    and not here would make every call fall back)."""
    import inspect

    for kernel, specs in ahead_of_time.SIGNATURES.items():
        params = inspect.signature(ahead_of_time._dispatcher(kernel).py_func).parameters
        for spec in specs:
            assert len(spec.split()) == len(params), kernel
