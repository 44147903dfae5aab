"""`ft-ompl bench coldstart`: what a first run costs against a later one.

Every run is a fresh interpreter (`python -m ft_ompl.cli`) with `NUMBA_CACHE_DIR` pointing at a
folder that starts empty, so the first run compiles every kernel it uses and the second loads
them from that folder:

- `ft-ompl plan scenarios/planar3r_corridor.toml`, cold then warm: wall-clock seconds of the
  whole command, and the plan's own kernel warm-up and planning times (`timings_ms`); cold with
  the helper process that compiles part of the kernels meanwhile (`ft_ompl.kernels.helper`, as a
  user runs it) and, for comparison, cold without it (`FT_OMPL_WARMUP_HELPER=0`);
- the README's first command (`plan --out plan.json && verify plan.json`), cold then warm;
- what the cold plan compiled, per kernel (specialisations and seconds, `CompileClock`), and
  where verify's time goes: its 200 reduced-space replans timed by part (the post-failure goal
  configurations, the OMPL setup, RRTConnect, the certificate's own recovery), measured in this
  process on the warm cache;
- every bundled scenario (`scenarios/*.toml`), `ft-ompl plan` cold then warm, each on a cache
  folder of its own: wall-clock seconds and their ratio, and the largest ratio of the planar and
  of the spatial scenarios (the target is at most 3 for both); and cold without the
  ahead-of-time kernels (`FT_OMPL_AOT=0`: every kernel compiled on first use), what they save;
- with `install=True` (slow): `pip install .` into a fresh virtual environment that sees this
  environment's packages (so the time is building and installing ft_ompl, not downloading its
  dependencies).

Ratios are measured in one run; absolute seconds on a shared machine are noisy.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

__all__ = ["bench_coldstart", "verify_breakdown"]

ROOT = Path(__file__).resolve().parents[2]
CORRIDOR = "scenarios/planar3r_corridor.toml"

# Run in the child: plan the corridor with the compile clock on, print timings and kernels.
_PLAN_AND_COUNT = """
import json, sys
import ft_ompl
from ft_ompl.kernels.cache import CompileClock
from ft_ompl.scenario.definition import load_scenario
from ft_ompl.methods.run import plan
with CompileClock() as clock:
    r = plan(load_scenario(sys.argv[1]))
print(json.dumps({"timings_ms": r.timings_ms, "kernels": clock.kernels, "compile_s": clock.seconds,
                  "package": ft_ompl.__file__}))
"""


def _run(argv: list[str], env: dict, cwd: Path) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=1800)
    elapsed = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(argv[:4])}… failed ({out.returncode}): {out.stderr[-1500:]}")
    return elapsed, out.stdout


def _env(cache: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "FT_OMPL_CACHE_DIR",
                                                             "FT_OMPL_WARMUP_HELPER")}
    env["NUMBA_CACHE_DIR"] = str(cache)
    return env


def _install(tmp: Path) -> tuple[float, str]:
    """Seconds of `pip install .` into a fresh venv whose site-packages sees this environment's
    (a .pth file), and that venv's python."""
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, capture_output=True)
    python = venv / ("Scripts" if sys.platform == "win32" else "bin") / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    here = sysconfig.get_paths()["purelib"]
    pth = Path(site, "_ft_ompl_bench_deps.pth")
    pth.write_text(here + "\n")  # pip sees the dependencies as installed
    elapsed, _ = _run([str(python), "-m", "pip", "install", "--quiet", str(ROOT)], dict(os.environ), tmp)
    # Then a site dir, so that its own .pth files (cmeel's pinocchio) are read too; not during
    # the install, where they would leak this environment's setuptools into pip's isolated build.
    pth.write_text(f"import site; site.addsitedir({here!r})\n")
    return elapsed, str(python)


def verify_breakdown(plan_file: str | Path, injections: int = 200) -> dict:
    """Where `verify_plan(plan_file, injections)` spends its time (warm kernels, this process):
    ms per injection of each part, timed by wrapping the functions verify calls."""
    from ft_ompl.verification import verify

    parts = {"replan": 0.0, "post_failure_goals": 0.0, "reduced_setup": 0.0, "certificate_recover": 0.0}
    originals = {name: getattr(verify, name) for name in ("_replan", "post_failure_configurations", "reduced_setup")}

    def timed(fn, key):
        def wrapper(*a, **kw):
            t0 = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                parts[key] += time.perf_counter() - t0
        return wrapper

    plan = verify.read_plan_file(plan_file)
    cert = plan.result.certificate
    cert_recover = type(cert).recover if cert is not None else None
    verify._replan = timed(originals["_replan"], "replan")
    verify.post_failure_configurations = timed(originals["post_failure_configurations"], "post_failure_goals")
    verify.reduced_setup = timed(originals["reduced_setup"], "reduced_setup")
    if cert_recover is not None:
        type(cert).recover = timed(cert_recover, "certificate_recover")
    try:
        t0 = time.perf_counter()
        report = verify.verify_plan(plan, injections=injections)
        total = time.perf_counter() - t0
    finally:
        for name, fn in originals.items():
            setattr(verify, name, fn)
        if cert_recover is not None:
            type(cert).recover = cert_recover
    rrt = parts["replan"] - parts["post_failure_goals"] - parts["reduced_setup"]
    per = 1e3 / max(injections, 1)
    return {
        "verify_total_s": total,
        "verify_injections": injections,
        "verify_ms_per_injection": total * per,
        "verify_post_failure_goals_ms_per_injection": parts["post_failure_goals"] * per,
        "verify_reduced_setup_ms_per_injection": parts["reduced_setup"] * per,
        "verify_rrtconnect_ms_per_injection": rrt * per,
        "verify_certificate_recover_ms_per_injection": parts["certificate_recover"] * per,
        "verify_share_of_injections": (parts["replan"] + parts["certificate_recover"]) / total,
        "verify_survived": report.survived,
    }


def bench_coldstart(*, seed: int = 0, install: bool = False) -> dict:
    """Cold/warm wall-clock seconds of `plan` on the corridor and of the README's first command,
    in fresh interpreters on a kernel cache that starts empty (module docstring)."""
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="ft_ompl_coldstart_") as name:
        tmp = Path(name)
        python = sys.executable
        if install:
            out["pip_install_s"], python = _install(tmp)
        cli = [python, "-m", "ft_ompl.cli"]
        _, stdout = _run([python, "-c", "from ft_ompl.kernels.ahead_of_time import status; print(status())"],
                         _env(tmp / "numba_status"), tmp)
        out["ahead_of_time"] = stdout.strip()
        scenario = str(ROOT / CORRIDOR)
        plan_json = str(tmp / "plan.json")
        # 1. `ft-ompl plan` alone, cold then warm (its own cache folder), as a user runs it: on
        # the cold cache with the helper process compiling part of the kernels meanwhile.
        env = _env(tmp / "numba_plan")
        for run in ("cold", "warm"):
            wall, stdout = _run([*cli, "plan", scenario, "--json"], env, tmp)
            t = json.loads(stdout)["timings_ms"]
            out[f"plan_{run}_s"] = wall
            out[f"plan_{run}_warm_up_ms"] = t["warm_up"]
            out[f"plan_{run}_warm_up_compile_ms"] = t["warm_up_compile"]
            out[f"plan_{run}_helper_wait_ms"] = t.get("warm_up_helper_wait", 0.0)
            out[f"plan_{run}_planning_ms"] = t["plan_total"]
            out[f"plan_{run}_compile_inside_planning_ms"] = t["compile"]
        out["plan_cold_over_warm"] = out["plan_cold_s"] / out["plan_warm_s"]
        out["plan_cold_over_warm_planning"] = out["plan_cold_planning_ms"] / out["plan_warm_planning_ms"]
        # The same cold run without the helper (one process compiles everything), and what it
        # compiled, per kernel (the library's plan, in a fresh cache folder each).
        serial = dict(_env(tmp / "numba_serial"), FT_OMPL_WARMUP_HELPER="0")
        out["plan_cold_serial_s"], _ = _run([*cli, "plan", scenario, "--json"], serial, tmp)
        out["plan_cold_serial_over_warm"] = out["plan_cold_serial_s"] / out["plan_warm_s"]
        _, stdout = _run([python, "-c", _PLAN_AND_COUNT, scenario], _env(tmp / "numba_count"), tmp)
        got = json.loads(stdout.strip().splitlines()[-1])
        out["package"] = str(Path(got["package"]).parent)  # the fresh install, with install=True
        out["plan_cold_compile_s"] = got["compile_s"]
        kernels = sorted(got["kernels"].items(), key=lambda kv: -kv[1][1])
        out["plan_cold_kernels"] = "; ".join(f"{k.rpartition('.')[2]} {n}x {s:.1f}s"
                                             for k, (n, s) in kernels if k.startswith("ft_ompl."))
        # 2. the README's first command (without its pip install), cold then warm (a new cache folder).
        env = _env(tmp / "numba_readme")
        for run in ("cold", "warm"):
            t_plan, _ = _run([*cli, "plan", scenario, "--out", plan_json], env, tmp)
            t_verify, _ = _run([*cli, "verify", plan_json], env, tmp)
            out[f"readme_{run}_plan_s"], out[f"readme_{run}_verify_s"] = t_plan, t_verify
            out[f"readme_{run}_s"] = t_plan + t_verify
        out["readme_cold_over_warm"] = out["readme_cold_s"] / out["readme_warm_s"]
        out.update(verify_breakdown(plan_json))
        out.update(_every_scenario(cli, tmp))
    return out


def _every_scenario(cli: list[str], tmp: Path) -> dict:
    """`ft-ompl plan` of every bundled scenario, cold then warm on its own cache folder, as
    installed (with the ahead-of-time kernels if the install built them) and, for comparison,
    with every kernel compiled on first use (`FT_OMPL_AOT=0`, a cache folder of its own)."""
    from tqdm import tqdm

    out: dict = {}
    worst = {"planar": 0.0, "spatial": 0.0}
    files = sorted((ROOT / "scenarios").glob("*.toml"))
    for path in tqdm(files, desc="cold/warm per scenario", unit="scenario", leave=False):
        env = _env(tmp / f"numba_{path.stem}")
        cold, _ = _run([*cli, "plan", str(path), "--json"], env, tmp)
        warm, stdout = _run([*cli, "plan", str(path), "--json"], env, tmp)
        kind = "planar" if json.loads(stdout)["scenario"]["robot"]["model"].startswith(("planar", "pa10_planar")) \
            else "spatial"
        out[f"{path.stem}_cold_s"], out[f"{path.stem}_warm_s"] = cold, warm
        out[f"{path.stem}_cold_over_warm"] = cold / warm
        worst[kind] = max(worst[kind], cold / warm)
        jit = dict(_env(tmp / f"numba_jit_{path.stem}"), FT_OMPL_AOT="0")
        out[f"{path.stem}_cold_without_aot_s"], _ = _run([*cli, "plan", str(path), "--json"], jit, tmp)
        out[f"{path.stem}_cold_without_aot_over_warm"] = out[f"{path.stem}_cold_without_aot_s"] / warm
    out["planar_worst_cold_over_warm"], out["spatial_worst_cold_over_warm"] = worst["planar"], worst["spatial"]
    return out
