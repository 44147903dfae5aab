"""Compiled kernels are cached per user, never inside the installed package."""

import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

import ft_ompl
from ft_ompl.kernels import cache as kernel_cache

ROOT = Path(__file__).resolve().parent.parent


def _clean_env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "FT_OMPL_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(extra)
    return env


def test_cache_folder_order(monkeypatch, tmp_path):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delenv("FT_OMPL_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    if sys.platform.startswith("linux"):
        assert kernel_cache.cache_dir() == tmp_path / "xdg" / "ft_ompl" / "numba"
    monkeypatch.setenv("FT_OMPL_CACHE_DIR", str(tmp_path / "own"))
    assert kernel_cache.cache_dir() == tmp_path / "own" / "numba"
    assert (tmp_path / "own" / "numba").is_dir()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba_set_by_user"))
    assert kernel_cache.cache_dir() == tmp_path / "numba_set_by_user"  # honoured as it is


def test_unwritable_cache_folder_falls_back_to_temp(monkeypatch, tmp_path):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("FT_OMPL_CACHE_DIR", str(blocker / "below"))  # cannot be created
    got = kernel_cache.cache_dir()
    assert not str(got).startswith(str(blocker)) and got.name == "numba"
    assert got.is_relative_to(tempfile.gettempdir())


def test_loaded_kernels_cache_outside_the_package():
    from ft_ompl.kernels import chain as chain_kernels, collision as collision_kernels

    package = Path(ft_ompl.__file__).resolve().parent
    kernels = [getattr(m, name) for m in (chain_kernels, collision_kernels) for name in dir(m)
               if hasattr(getattr(m, name), "_cache")]
    assert len(kernels) >= 10
    for k in kernels:
        path = Path(k._cache._cache_path).resolve()
        assert package not in path.parents, f"{k.__name__} caches in {path}"
        assert path.is_relative_to(Path(os.environ["NUMBA_CACHE_DIR"]).resolve())


def test_read_only_install_plans_and_writes_nothing_into_it(tmp_path):
    """A copy of the package in a read-only folder (as a system site-packages would be) plans a
    bundled scenario from a cold kernel cache; the install folder is left exactly as it was and the
    kernels land in the user's cache folder. (As root the permission bits do not stop writes, so
    the check is on the folder's content, which is the property that matters.)

    The same runs check the plan's timings: on the cold cache, compiling happens in the
    kernel warm-up, none inside the planning, whose time stays comparable to the second run's
    (a fresh interpreter on the now warm cache, where the warm-up only loads); and the cold run
    compiles each kernel once, and none that a planar arm among disks does not need."""
    site = tmp_path / "site"
    shutil.copytree(ROOT / "ft_ompl", site / "ft_ompl", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    before = sorted(str(p.relative_to(site)) for p in site.rglob("*"))
    for p in [site, *site.rglob("*")]:
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    cache_home = tmp_path / "cache"
    # The kernels compiled on first use (without the ahead-of-time module: see test_ahead_of_time.py).
    env = _clean_env(PYTHONPATH=str(site), XDG_CACHE_HOME=str(cache_home), HOME=str(tmp_path / "home"),
                     PYTHONDONTWRITEBYTECODE="1", FT_OMPL_AOT="0")
    code = ("import json, sys, ft_ompl; from ft_ompl.scenario.definition import load_scenario; from ft_ompl.methods.run import plan; "
            f"assert ft_ompl.__file__.startswith({str(site)!r}), ft_ompl.__file__; "
            "from ft_ompl.kernels.cache import CompileClock; clock = CompileClock().__enter__(); "
            f"r = plan(load_scenario({str(ROOT / 'scenarios' / 'planar3r_corridor.toml')!r})); "
            "print(json.dumps({'status': r.status.value, 'timings_ms': r.timings_ms, 'kernels': clock.kernels}))")
    runs = []
    try:
        for _ in ("cold", "warm"):
            out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                                 timeout=300)
            assert out.returncode == 0, out.stderr[-2000:]
            runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    finally:
        for p in [site, *site.rglob("*")]:
            p.chmod(p.stat().st_mode | stat.S_IWUSR)
    assert [r["status"] for r in runs] == ["certified", "certified"]
    after = sorted(str(p.relative_to(site)) for p in site.rglob("*"))
    assert after == before, f"written into the install folder: {sorted(set(after) - set(before))[:5]}"
    cached = list((cache_home / "ft_ompl" / "numba").rglob("*.nbi"))
    assert len(cached) >= 5, "the kernels were not cached in the user's cache folder"
    cold, warm = (r["timings_ms"] for r in runs)
    # What the cold run compiled: one specialisation of every kernel, and nothing of
    # what a planar arm among disks does not run (the spatial chain, the box distance).
    ours = {name.rpartition(".")[2]: count for name, (count, _) in runs[0]["kernels"].items()
            if name.startswith("ft_ompl.")}
    assert {"states_clearance", "_state_clearance", "monotone_paths_free"} <= set(ours), ours
    assert max(ours.values()) == 1, ours
    assert not {"chain_frames", "mul33", "rotation_about", "_seg_box_d2"} & set(ours), ours
    assert cold["warm_up_compile"] > 1000.0, cold  # the cache was cold: the warm-up compiled
    assert cold["compile"] == 0.0 and warm["compile"] == 0.0, (cold, warm)  # nothing left to the planning
    assert warm["warm_up_compile"] == 0.0, warm  # the second run loaded every kernel from the cache
    assert cold["plan_total"] < cold["warm_up"], cold
    # Comparable, on a shared machine: a kernel compiled inside the planning costs seconds.
    assert cold["plan_total"] < 4.0 * warm["plan_total"] + 500.0, (cold, warm)


def test_compile_clock_counts_compiling_once_per_specialisation():
    from numba import njit

    @njit  # not cached: defined here, so it compiles now whatever the cache holds
    def twice(x):
        return 2 * x

    with kernel_cache.CompileClock() as clock:
        twice(1.0)
        twice(2.0)  # the same specialisation: nothing more to compile
    name = f"{__name__}.test_compile_clock_counts_compiling_once_per_specialisation.<locals>.twice"
    assert clock.kernels[name][0] == 1 and clock.seconds > 0.0
    seconds = clock.seconds
    with kernel_cache.CompileClock() as again:
        twice(3.0)
        twice(np.arange(3))  # a second specialisation (an int64 array)
    assert again.kernels[name][0] == 1 and clock.seconds == seconds  # the first clock stopped at its exit


def test_bench_install_flag_is_for_coldstart_only():
    from ft_ompl.cli import main

    assert main(["bench", "collision", "--install"]) == 2
