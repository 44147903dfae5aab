"""`ft-ompl bench recovery`: run-time recovery latency, on and off the certificate."""

from __future__ import annotations

import time as _time

import numpy as np

from ft_ompl.runtime.brake_safety import brake_safe_trajectory
from ft_ompl.runtime.recovery import context_for

__all__ = ["bench_recovery"]


def bench_recovery(*, seed: int = 0, directory: str = "scenarios", locks: int = 100, off_locks: int = 10,
                   budget: float = 0.5) -> dict:
    """Run-time recovery latency on the certified bundled scenarios (`ft-ompl bench recovery`):
    `locks` random (time, failure-prone joint) along the nominal trajectory (moving: braking,
    certificate, trajectory), and `off_locks` configurations perturbed 2–3° per joint off the
    path (at rest; replanning within `budget` s when off the certificate). Median and max ms per
    scenario (wall clock, and CPU time for the on-certificate calls); the one-off preparation of
    a plan (`context_for`) is reported apart. The nominal trajectory is the brake-safe timing
    that `plan --trajectory` writes (`ft_ompl.runtime.brake_safety`), so the moving locks are
    those a controller following the plan meets; `{name}_speed_max_deg_s` is the fastest."""
    from pathlib import Path

    from ft_ompl.methods.run import plan
    from ft_ompl.plans.result import PlanStatus
    from ft_ompl.scenario.definition import load_scenario
    from ft_ompl.checking.validation import point_at_fraction

    rng = np.random.default_rng(seed)
    out: dict = {}
    for file in sorted(Path(directory).glob("*.toml")):
        result = plan(load_scenario(file))
        if result.status is not PlanStatus.CERTIFIED:
            continue
        name = file.stem
        result.trajectory = brake_safe_trajectory(result)[0]
        t0 = _time.perf_counter()
        ctx = context_for(result)
        out[f"{name}_prepare_ms"] = 1e3 * (_time.perf_counter() - t0)
        prone = result.scenario.robot.failure_prone
        duration = ctx.nominal_trajectory.duration
        on, on_cpu, certified, speed = [], [], 0, 0.0
        for k in range(locks):
            t = float(rng.uniform(0, duration))
            t1, c1 = _time.perf_counter(), _time.process_time()
            rec = ctx.recover(int(prone[k % len(prone)]), time=t)
            on.append(1e3 * (_time.perf_counter() - t1))
            on_cpu.append(1e3 * (_time.process_time() - c1))
            certified += rec.certified
            speed = max(speed, float(np.abs(rec.velocity).max()))
        off, found, off_cert, tried = [], 0, 0, 0
        n = result.scenario.robot.n
        while tried < off_locks:
            q0, _ = point_at_fraction(result.path, float(rng.uniform()))
            q = q0 + np.radians(rng.uniform(2.0, 3.0, n)) * rng.choice([-1, 1], n)
            if not ctx.validator.states_valid(q[None])[0]:
                continue
            t1 = _time.perf_counter()
            rec = ctx.recover(int(prone[tried % len(prone)]), q=q, budget=budget)
            off.append(1e3 * (_time.perf_counter() - t1))
            found += rec.found
            off_cert += rec.certified
            tried += 1
        out.update({f"{name}_on_median_ms": float(np.median(on)), f"{name}_on_max_ms": float(np.max(on)),
                    # CPU time of this process: what the call costs, without waiting for a busy machine's cores
                    f"{name}_on_cpu_median_ms": float(np.median(on_cpu)), f"{name}_on_cpu_max_ms": float(np.max(on_cpu)),
                    f"{name}_on_certified": certified / locks, f"{name}_speed_max_deg_s": float(np.degrees(speed)),
                    f"{name}_off_median_ms": float(np.median(off)), f"{name}_off_max_ms": float(np.max(off)),
                    f"{name}_off_found": found / off_locks, f"{name}_off_certified": off_cert / off_locks})
    return out
