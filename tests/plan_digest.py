"""A compact, comparable digest of a plan file (for the 'outputs unchanged' fixtures).

The digest is of the full layout (`plan_to_json(result, full=True)`, every dense surface path and
pk alternate trajectory stored, 0.2–6 MB), so that it pins the dense content that compact files
regenerate on load; the `layout` marker itself is dropped. The digest keeps every scalar and
every small array as they are, and replaces each large numeric array by its shape, sum, sum of
squares and first and last rows, which any change of a stored configuration would alter.
Timings are dropped: they are the only part of a plan file that is not a function of the scenario.

Regenerate (only when a change of output is intended, and say so in the commit):
    python tests/plan_digest.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

FIXTURE = Path(__file__).parent / "fixtures" / "plan_digests.json"
ROOT = Path(__file__).resolve().parent.parent
SMALL = 64  # arrays with at most this many numbers are kept whole
COUNTER_RTOL = 1e-3  # work counters of 1,000 and more (see `mismatches`)
DIGEST_TIME_LIMIT = 300.0  # s of wall-clock time per digested plan (see `plan_digest`)


def _numeric(x) -> np.ndarray | None:
    if not isinstance(x, list) or not x:
        return None
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return None
    return a if a.dtype == float and a.ndim >= 1 else None


def digest(value):
    """The digest of one plan-file value (recursively)."""
    if isinstance(value, dict):
        return {k: digest(v) for k, v in sorted(value.items()) if k != "timings_ms"}
    if isinstance(value, list):
        a = _numeric(value)
        if a is not None and a.size > SMALL:
            flat = a.reshape(len(a), -1)
            return {"__array__": list(a.shape), "sum": float(a.sum()), "sumsq": float((a * a).sum()),
                    "first": flat[0].tolist(), "last": flat[-1].tolist()}
        if a is None and len(value) > 1 and all(_numeric(v) is not None for v in value):
            # ragged lists of arrays (one path per window sample): each one's length and sum
            arrays = [np.asarray(v, dtype=float) for v in value]
            return {"__ragged__": len(arrays), "lengths": [len(v) for v in arrays],
                    "sums": [float(v.sum()) for v in arrays], "sumsq": float(sum((v * v).sum() for v in arrays))}
        return [digest(v) for v in value]
    return value


def mismatches(expected, actual, path: str = "", rtol: float = 1e-9) -> list[str]:
    """Where two digests differ (numbers to a relative tolerance), as 'key.path: a != b'."""
    out: list[str] = []
    if isinstance(expected, dict) and isinstance(actual, dict):
        for k in sorted(set(expected) | set(actual)):
            if k not in expected or k not in actual:
                out.append(f"{path}.{k}: only in {'expected' if k in expected else 'actual'}")
            else:
                out += mismatches(expected[k], actual[k], f"{path}.{k}", rtol)
    elif isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            out.append(f"{path}: length {len(expected)} != {len(actual)}")
        else:
            for i, (e, a) in enumerate(zip(expected, actual)):
                out += mismatches(e, a, f"{path}[{i}]", rtol)
    elif isinstance(expected, float) or isinstance(actual, float):
        if not (isinstance(expected, (int, float)) and isinstance(actual, (int, float))
                and math.isclose(expected, actual, rel_tol=rtol, abs_tol=1e-9)):
            out.append(f"{path}: {expected!r} != {actual!r}")
    elif _work_counter(path, expected, actual):
        # How many states a search checked can move by a few between machines (a float tie in
        # a bisection); the plan it found may not, and is compared above exactly.
        if not math.isclose(expected, actual, rel_tol=COUNTER_RTOL):
            out.append(f"{path}: {expected!r} != {actual!r} (a work counter, compared to {COUNTER_RTOL:.0e})")
    elif expected != actual:
        out.append(f"{path}: {expected!r} != {actual!r}")
    return out


def _work_counter(path: str, expected, actual) -> bool:
    """A large integer statistic (states or evaluations counted), not an output of the plan."""
    return (path.startswith(".stats.") and all(isinstance(v, int) and not isinstance(v, bool) for v in (expected, actual))
            and max(abs(expected), abs(actual)) >= 1000)


def cases() -> list[tuple[str, str]]:
    """(scenario file, method): every bundled scenario of r = 1 with the default method, and the
    planar 3R ones with the fixed-path baseline too (its spatial runs take 10 s and more). The
    planar 4R (r = 2) plans with lazy recoverability, whose recoveries are replanned within CPU
    budgets: not bit-stable across machines, it is checked by tests/test_lazy_r2.py instead."""
    out = []
    for f in sorted((ROOT / "scenarios").glob("*.toml")):
        if f.name.startswith("planar4r"):
            continue
        out.append((f.name, "surface"))
        if f.name.startswith("planar3r"):
            out.append((f.name, "pk"))
    return out


def plan_digest(scenario_file: str, method: str) -> dict:
    from ft_ompl.methods.run import plan
    from ft_ompl.planfile.format import plan_to_json
    from ft_ompl.scenario.definition import load_scenario

    scenario = load_scenario(ROOT / "scenarios" / scenario_file)
    # The digest is of the plan, not of the machine's speed: a budget no busy machine runs out of
    # (pa10_forward takes 17 s of its 30 s alone, and ran out with four processes on two cores).
    data = plan_to_json(plan(scenario, method, time_limit=max(DIGEST_TIME_LIMIT, scenario.planner.time_limit)),
                        full=True)
    data.pop("scenario", None)  # the scenario's source text: compared by the scenario files themselves
    data.pop("layout", None)  # which layout was digested is fixed here (full), not content
    return digest(json.loads(json.dumps(data)))


if __name__ == "__main__":
    FIXTURE.parent.mkdir(exist_ok=True)
    table = {f"{f}:{m}": plan_digest(f, m) for f, m in cases()}
    FIXTURE.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size} bytes, {len(table)} plans)")
