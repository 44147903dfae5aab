"""The warm-up's helper process: on a cold kernel cache it compiles part of the kernels
into the shared cache while the planning process compiles the rest; the plan does not depend on
it, and a warm cache starts none. It serves installs without the ahead-of-time kernels
(`ft_ompl.kernels.ahead_of_time`), which these tests switch off."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ft_ompl.kernels import helper as kernel_helper

ROOT = Path(__file__).resolve().parent.parent
CORRIDOR = ROOT / "scenarios" / "planar3r_corridor.toml"
needs_two_cpus = pytest.mark.skipif(kernel_helper._cpus() < 2, reason="a helper needs a second CPU")


def _env(cache: Path, **extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "FT_OMPL_CACHE_DIR",
                                                             kernel_helper.ENV_SWITCH)}
    env.update(NUMBA_CACHE_DIR=str(cache), **{kernel_helper.ENV_SWITCH: "1"})  # whatever the load
    env["FT_OMPL_AOT"] = "0"  # the kernels compiled on first use, as by an install without a C compiler
    env.update(extra)
    return env


def _python(code: str, env: dict) -> dict:
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


_SPLIT = f"""
import json
from ft_ompl.kernels.cache import CompileClock
from ft_ompl.kernels.helper import start_helper
from ft_ompl.methods.warmup import warm_up
from ft_ompl.scenario.definition import load_scenario
helper = start_helper({str(CORRIDOR)!r})
assert helper is not None
KILL
with CompileClock() as clock:
    warm = warm_up(load_scenario({str(CORRIDOR)!r}), helper=helper)
print(json.dumps({{"main": sorted(k.rpartition(".")[2] for k in clock.kernels), "exit": helper.finish(wait=True),
                  "done": sorted(helper.done), "waited": warm.helper_wait_seconds,
                  "again": start_helper({str(CORRIDOR)!r}) is not None}}))
"""


@needs_two_cpus
def test_the_helper_compiles_its_steps_and_this_process_only_loads_them(tmp_path):
    got = _python(_SPLIT.replace("KILL", ""), _env(tmp_path / "cache"))
    assert got["exit"] == 0 and got["done"] == ["all", "shared", "states"], got
    # The per-state check and the state batches were compiled by the helper and only loaded
    # here; the continuum's link clearances and the monotone paths were compiled here.
    assert not {"_state_clearance", "states_clearance"} & set(got["main"]), got
    assert {"states_link_clearance", "monotone_paths_free"} <= set(got["main"]), got
    assert got["waited"] > 0.0
    assert not got["again"], "a second helper was started on the now warm cache"


@needs_two_cpus
def test_a_helper_that_dies_costs_only_time(tmp_path):
    got = _python(_SPLIT.replace("KILL", "helper.finish(wait=False)"), _env(tmp_path / "cache"))
    assert got["exit"] is None and got["done"] == [], got  # stopped before it did anything
    assert {"_state_clearance", "states_clearance", "monotone_paths_free", "states_link_clearance"} <= set(got["main"]), got


def _plan_cli(env: dict) -> dict:
    out = subprocess.run([sys.executable, "-m", "ft_ompl.cli", "plan", str(CORRIDOR), "--json"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout)


@needs_two_cpus
def test_cli_plan_on_a_cold_cache_is_the_same_plan_with_or_without_the_helper(tmp_path):
    helped = _plan_cli(_env(tmp_path / "a"))
    alone = _plan_cli(_env(tmp_path / "b", FT_OMPL_WARMUP_HELPER="0"))
    warm = _plan_cli(_env(tmp_path / "a"))
    assert "warm_up_helper_wait" in helped["timings_ms"] and "warm_up_helper_wait" not in alone["timings_ms"]
    assert "warm_up_helper_wait" not in warm["timings_ms"]  # the marker: no helper on a warm cache
    assert warm["timings_ms"]["warm_up_compile"] == 0.0
    for run in (helped, alone, warm):
        assert run["timings_ms"]["compile"] == 0.0  # nothing compiled inside the planning
        run.pop("timings_ms")
    assert helped == alone == warm


def test_no_helper_when_compiled_ahead_of_time_switched_off_busy_or_no_file(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv(kernel_helper.ENV_SWITCH, "1")
    monkeypatch.setattr(kernel_helper, "_ahead_of_time", lambda: True)
    assert kernel_helper.start_helper(CORRIDOR) is None  # nothing for it to compile
    monkeypatch.setattr(kernel_helper, "_ahead_of_time", lambda: False)
    monkeypatch.setenv(kernel_helper.ENV_SWITCH, "0")
    assert kernel_helper.start_helper(CORRIDOR) is None
    monkeypatch.setenv(kernel_helper.ENV_SWITCH, "1")
    assert kernel_helper.start_helper(tmp_path / "missing.toml") is None
    monkeypatch.delenv(kernel_helper.ENV_SWITCH)
    monkeypatch.setattr(kernel_helper, "_cpus", lambda: 1)
    assert not kernel_helper._idle_cpu() and kernel_helper.start_helper(CORRIDOR) is None
    monkeypatch.setattr(kernel_helper, "_cpus", lambda: 2)
    monkeypatch.setattr(kernel_helper.os, "getloadavg", lambda: (1.9, 1.0, 1.0))
    assert not kernel_helper._idle_cpu()  # both CPUs busy
    monkeypatch.setattr(kernel_helper.os, "getloadavg", lambda: (0.4, 1.0, 1.0))
    assert kernel_helper._idle_cpu()


def test_the_marker_follows_the_scenario_file_and_the_method(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    scenario = tmp_path / "s.toml"
    scenario.write_text(CORRIDOR.read_text())
    a = kernel_helper._marker(scenario, "surface", None)
    assert a == kernel_helper._marker(scenario, "surface", None)
    assert a != kernel_helper._marker(scenario, "pk", None) != kernel_helper._marker(scenario, "surface", False)
    scenario.write_text(CORRIDOR.read_text() + "\n# changed\n")
    assert kernel_helper._marker(scenario, "surface", None) != a
    assert a.is_relative_to(tmp_path / "cache")


@needs_two_cpus
def test_a_warm_cache_without_a_marker_waits_for_no_helper(tmp_path):
    """The kernels cached by a run without a helper (so no marker): the next run starts one, but
    finds everything cached, stops it and waits for nothing."""
    cache = tmp_path / "cache"
    alone = _plan_cli(_env(cache, FT_OMPL_WARMUP_HELPER="0"))
    assert alone["timings_ms"]["warm_up_compile"] > 0.0
    got = _python(_SPLIT.replace("KILL", ""), _env(cache))
    assert got["waited"] == 0.0 and got["main"] == [] and got["exit"] is None, got
