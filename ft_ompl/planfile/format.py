"""Plan files (docs/design.md §13): a `PlanResult` as JSON and back.

Every configuration is a joint vector in radians, unwrapped, and every path is sampled at the
collision resolution. The file carries its scenario, so `ft-ompl verify` needs nothing else.
Apart from `timings_ms`, a plan file depends only on the scenario (including its seed).

Two layouts (key `layout`; a file without it is a full one, as every file before layouts was):

- **compact** (the default of `save_plan` and `ft-ompl plan --out`): a certificate is stored by
  its parameters only — surface: θs, window samples and v, per-sample shape (slopes, α), the
  resolution; pk: the Cartesian path, node postures and steps — and the dense paths are
  regenerated on load. The nominal path stays explicit (it is what the robot runs and what
  fault injection locks joints on), and so does everything `verify` needs.
- **full** (`full=True`, `ft-ompl plan --full`): also the dense, derived paths — surface:
  `surface.paths` (one per window sample), `surface.v`, `box`; pk:
  `pk.alternate_trajectories` — for tools that read paths without this library.

Reading validates the file (`ft_ompl.plans.reader`): a file that cannot be a plan raises
`PlanFileError` naming the file and the key; stored dense paths that disagree with what the
certificate regenerates are read but listed as inconsistencies (`PlanFile.inconsistencies`),
which `verify` reports as a failed, inconsistent plan.

Each method's keys, statuses, writer and reader are its record's `codec`
(`ft_ompl.methods.registry`), so a new method brings its own.

This module imports no OMPL (nor any viewer): reading a plan file to view it, check it or
recover from it works where OMPL is not installed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ft_ompl.plans.reader import CommonPart, Inconsistency, PlanFileError, PlanMethod, Reader
from ft_ompl.methods.registry import METHODS
from ft_ompl.plans.tolerance import Tolerance
from ft_ompl.plans.result import PlanResult, PlanStatus
from ft_ompl.robot.model import RobotError
from ft_ompl.scenario.definition import Scenario, ScenarioError, scenario_from_dict
from ft_ompl.runtime.trajectory import Trajectory

__all__ = ["PLAN_FORMAT", "LAYOUTS", "PlanMethod", "PlanFile", "PlanFileError", "plan_to_json",
           "plan_from_json", "read_plan_data", "read_plan_file", "save_plan", "load_plan"]

PLAN_FORMAT = "ft_ompl.plan/1"
LAYOUTS = ("compact", "full")


@dataclass(frozen=True, kw_only=True, eq=False)
class PlanFile:
    """A plan file as read: the result, and what the checks found.

    stored_paths: every dense path the file stores (plan-file key -> (M, n) radians), which
    `verify` checks itself; inconsistencies: stored values the certificate does not regenerate."""

    result: PlanResult
    layout: str
    origin: str
    stored_paths: dict[str, np.ndarray] = field(default_factory=dict)
    inconsistencies: tuple[Inconsistency, ...] = ()

    @property
    def consistent(self) -> bool:
        return not self.inconsistencies


# --- the file ---------------------------------------------------------------------------------------------


def _read_common(data: dict, r: Reader) -> CommonPart:
    """The keys every method shares, validated (the statuses allowed come from each method's codec)."""
    methods = {name: record.codec for name, record in METHODS.items()}
    layout = r.string(data["layout"], "layout", choices=LAYOUTS) if data.get("layout") is not None else "full"
    method = r.string(r.field(data, "method", "method"), "method", choices=tuple(methods))
    status = r.string(r.field(data, "status", "status"), "status", choices=methods[method].statuses)
    own = methods[method].keys
    for key in sorted({k for m in methods.values() for k in m.keys} - set(own)):
        if data.get(key) is not None:
            r.fail(key, f"present, but a {method} plan has no {key!r} (its certificate keys: {', '.join(own) or 'none'})")
    scenario = _scenario(r.obj(data, "scenario", "scenario"), r)
    robot = scenario.robot
    if r.string(r.field(data, "robot", "robot"), "robot") != robot.name:
        r.fail("robot", f"{data['robot']!r} is not the scenario's robot {robot.name!r}")
    prone = r.numbers(r.field(data, "failure_prone", "failure_prone"), "failure_prone", (None,), integer=True)
    if sorted(prone.tolist()) != [j + 1 for j in robot.failure_prone]:
        r.fail("failure_prone", "is not the scenario's robot.failure_prone")
    reason = data.get("reason")
    reason = "" if reason is None else r.string(reason, "reason")
    stats = r.obj(data, "stats", "stats", optional=True) or {}
    timings = r.obj(data, "timings_ms", "timings_ms", optional=True) or {}
    res = scenario.planner.collision_resolution
    path = None
    if r.field(data, "nominal_path", "nominal_path") is not None:
        path = r.path(data["nominal_path"], "nominal_path", robot.n, res)
        r.on_target(scenario, path[:1], "nominal_path[0]", scenario.start, "the start x_s")
        r.on_target(scenario, path[-1:], f"nominal_path[{len(path) - 1}]", scenario.goal, "the goal manifold")
    elif status in methods[method].needs_path:
        r.fail("nominal_path", f"missing: a {status} {method} plan has a nominal path")
    start = r.field(data, "start_config", "start_config")
    if (path is None) != (start is None):
        r.fail("start_config", "must be nominal_path[0], or null without a nominal path")
    if path is not None:
        r.same(r.numbers(start, "start_config", (robot.n,)), path[0], "start_config", "nominal_path[0]")
    return CommonPart(layout=layout, method=method, status=status, scenario=scenario, path=path, reason=reason,
                      stats=stats, timings_ms=timings)


def _scenario(raw: dict, r: Reader) -> Scenario:
    try:
        return scenario_from_dict(raw, origin=f"{r.origin}: scenario")
    except (ScenarioError, RobotError) as exc:
        msg = str(exc).removeprefix(f"{r.origin}: scenario: ")
        raise PlanFileError(f"{r.origin}: malformed plan file: scenario: {msg}") from None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        r.fail("scenario", f"malformed ({exc.__class__.__name__}: {exc})")


def plan_to_json(result: PlanResult, *, full: bool = False) -> dict:
    """The plan file of a result (see the module docstring): compact, or with `full` also the
    dense derived paths (today's `plan --json` layout)."""
    if result.method not in METHODS:
        raise ValueError(f"no plan-file layout for method {result.method!r} (it has no record in the registry)")
    sc = result.scenario
    out: dict = {
        "format": PLAN_FORMAT,
        "layout": "full" if full else "compact",
        "method": result.method,
        "status": result.status.value,
        "reason": result.reason,
        "scenario": sc.source,
        "robot": sc.robot.name,
        "failure_prone": [j + 1 for j in sc.robot.failure_prone],
        "start_config": None if result.start_config is None else result.start_config.tolist(),
        "nominal_path": None if result.path is None else result.path.tolist(),
        "window": None,
        "surface": None,
        "stats": result.stats,
        "timings_ms": result.timings_ms,
        # what the certificate proves: {"kind": "continuum" | "samples", "resolution_deg": …}
        "guarantee": None if result.certificate is None else result.certificate.guarantee.to_json(),
    }
    out.update(METHODS[result.method].codec.write(result, full))
    if result.trajectory is not None:  # only when asked for (plan --trajectory)
        out["trajectory"] = result.trajectory.to_json()
    if result.tolerance is not None:  # a partial plan: the joints it does not tolerate
        out["tolerance"] = result.tolerance.to_json()
    return out


def read_plan_data(data: dict, *, origin: str = "<plan>") -> PlanFile:
    """Validate a plan file's data and rebuild its result (and certificate).

    Raises `PlanFileError` ("ORIGIN: KEY: what is wrong") when the data cannot be a plan file."""
    r = Reader(origin)
    if not isinstance(data, dict):
        raise PlanFileError(f"{origin}: not an ft_ompl plan file (expected a JSON object)")
    if data.get("format") != PLAN_FORMAT:
        r.fail("format", f"not an ft_ompl plan file (format should be {PLAN_FORMAT!r})")
    try:
        c = _read_common(data, r)
        certificate, stored, found = METHODS[c.method].codec.read_certificate(data, r, c)
    except (KeyError, TypeError, IndexError, AttributeError) as exc:  # a gap in the checks: still one line
        raise PlanFileError(f"{origin}: malformed plan file ({exc.__class__.__name__}: {exc})") from None
    stated, given = data.get("guarantee"), None if certificate is None else certificate.guarantee.to_json()
    if stated is not None and not isinstance(stated, dict):
        r.fail("guarantee", "expected an object {kind, resolution_deg} or null")
    if "guarantee" in data and not _same_guarantee(stated, given):
        found = [*found, Inconsistency("guarantee", f"states {stated!r}, but the certificate gives {given!r}")]
    result = PlanResult(status=PlanStatus(c.status), method=c.method, scenario=c.scenario, path=c.path,
                        certificate=certificate, reason=c.reason, stats=c.stats, timings_ms=c.timings_ms)
    if (data.get("tolerance") is not None) != (c.status == PlanStatus.PARTIAL.value):
        r.fail("tolerance", "a partial plan states its tolerance, and only a partial plan does")
    if data.get("tolerance") is not None:
        result.tolerance = Tolerance.from_json(data["tolerance"], n=c.scenario.robot.n,
                                               tolerated=c.scenario.robot.failure_prone, fail=r.fail)
    if data.get("trajectory") is not None:
        try:
            result.trajectory = Trajectory.from_json(data["trajectory"])
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            r.fail("trajectory", f"malformed ({exc.__class__.__name__}: {exc})")
    return PlanFile(result=result, layout=c.layout, origin=origin, stored_paths=stored, inconsistencies=tuple(found))


def _same_guarantee(a: dict | None, b: dict | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    try:
        return (a.get("kind") == b.get("kind") and a.get("statement") == b.get("statement")
                and abs(float(a.get("resolution_deg")) - float(b.get("resolution_deg"))) <= 1e-9)
    except (TypeError, ValueError):
        return False


def plan_from_json(data: dict, *, origin: str = "<plan>") -> PlanResult:
    """Rebuild a result (and its certificate) from a plan file's data (validated; see
    `read_plan_data`, which also reports inconsistencies)."""
    return read_plan_data(data, origin=origin).result


def save_plan(result: PlanResult, path: str | Path, *, full: bool = False) -> None:
    """Write the plan file of a result (one JSON object and a newline); compact unless `full`."""
    Path(path).write_text(json.dumps(plan_to_json(result, full=full)) + "\n", encoding="utf-8")


def read_plan_file(path: str | Path) -> PlanFile:
    """Read and validate a plan file (either layout); raises `PlanFileError` (a ValueError)
    naming the file and the key on bad content."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise PlanFileError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PlanFileError(f"{path}: not a readable JSON plan ({exc})") from None
    return read_plan_data(data, origin=str(path))


def load_plan(path: str | Path) -> PlanResult:
    """Read a plan file (either layout) into a result; raises `PlanFileError` (a ValueError)
    with the file name and the key on bad content."""
    return read_plan_file(path).result
