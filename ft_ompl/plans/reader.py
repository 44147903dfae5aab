"""Plan files are untrusted input: the checks that `ft_ompl.planfile.format` runs when it reads one.

Two kinds of check, with different outcomes:

- **Validation** (`Reader`, used by `ft_ompl.planfile.format`'s readers): types, shapes (n joints everywhere), finiteness,
  lengths, ranges and the geometric facts a plan states about itself — the nominal path starts
  at the start configuration on x_s and ends on the goal manifold, window samples lie on x_g,
  the window's v rises from 0 to 1, shapes and α stay inside their monotone bounds. A failure
  raises `PlanFileError` ("FILE: malformed plan file: KEY: what is wrong"): the file cannot be
  read, `ft-ompl` exits 2.
- **Consistency** (`Inconsistency`, `compare_paths`): where a file stores something its
  certificate's parameters regenerate (dense surface paths, the nominal path, pk alternate
  trajectories), the two must agree to `REGEN_TOL`; otherwise the plan is read but reported
  *inconsistent*, and `ft-ompl verify` fails it.

Tolerances (radians unless stated; task errors are unitless, positions divided by the reach):
`TASK_TOL` a configuration "on" a task point; `SAME_TOL` a redundant copy of a value (start
configuration, box, v); `REGEN_TOL` a stored path against its regeneration; `STEP_TOL` slack on
"consecutive states at most the collision resolution apart".

This module imports no OMPL and no viewer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, NoReturn

import numpy as np

from ft_ompl.robot.kinematics import TaskPoint, task_errors_batch
from ft_ompl.plans.result import PlanResult, PlanStatus
from ft_ompl.scenario.definition import Scenario

__all__ = ["PlanFileError", "Inconsistency", "Reader", "CommonPart", "PlanMethod", "ReadOut", "compare_paths",
           "certificate_absent", "stated_resolution",
           "TASK_TOL", "SAME_TOL", "REGEN_TOL", "STEP_TOL"]

TASK_TOL = 1e-6  # unitless task error of a configuration said to be on x_s / x_g / a path point
SAME_TOL = 1e-9  # rad: a value stored twice (start_config vs nominal_path[0], box, v, α vs slopes)
REGEN_TOL = 1e-9  # rad: a stored dense path against the one the certificate regenerates
STEP_TOL = 1e-9  # rad: slack on the resolution between consecutive states of a stored path


class PlanFileError(ValueError):
    """A plan file that cannot be read: one line, "FILE: malformed plan file: KEY: what is wrong"."""


@dataclass(frozen=True)
class Inconsistency:
    """A stored value that disagrees with what the certificate's parameters regenerate."""

    key: str  # plan-file key, e.g. "surface.paths[3]"
    why: str

    def to_json(self) -> dict:
        return {"key": self.key, "why": self.why}


def _kind(x: Any) -> str:
    return "null" if x is None else {dict: "object", list: "array", str: "string", bool: "boolean"}.get(
        type(x), "number" if isinstance(x, (int, float)) else type(x).__name__)


class Reader:
    """Typed access to a plan file's JSON data; every failure names the file and the key."""

    def __init__(self, origin: str):
        self.origin = origin

    def fail(self, key: str, what: str) -> NoReturn:
        raise PlanFileError(f"{self.origin}: malformed plan file: {key}: {what}")

    # --- containers ------------------------------------------------------------------------------
    def obj(self, parent: dict, name: str, key: str, *, optional: bool = False) -> dict | None:
        """parent[name] as an object (None when optional and missing or null)."""
        x = self.field(parent, name, key, optional=optional)
        if x is None and optional:
            return None
        if not isinstance(x, dict):
            self.fail(key, f"expected an object, got {_kind(x)}")
        return x

    def field(self, parent: dict, name: str, key: str, *, optional: bool = False) -> Any:
        if name not in parent:
            if optional:
                return None
            self.fail(key, "missing")
        return parent[name]

    def array_of(self, x: Any, key: str, *, min_len: int = 0) -> list:
        if not isinstance(x, list):
            self.fail(key, f"expected an array, got {_kind(x)}")
        if len(x) < min_len:
            self.fail(key, f"expected at least {min_len} entries, got {len(x)}")
        return x

    # --- scalars ---------------------------------------------------------------------------------
    def number(self, x: Any, key: str, *, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False) -> float:
        """A finite JSON number in [lo, hi] (or (lo, hi] with lo_open)."""
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            self.fail(key, f"expected a number, got {_kind(x)}")
        v = float(x)
        if not math.isfinite(v):
            self.fail(key, f"expected a finite number, got {v}")
        if v < lo or v > hi or (lo_open and v == lo):
            self.fail(key, f"{v:g} is out of range {'(' if lo_open else '['}{lo:g}, {hi:g}]")
        return v

    def integer(self, x: Any, key: str, *, lo: int = -(2**62), hi: int = 2**62) -> int:
        if isinstance(x, bool) or not isinstance(x, int):
            self.fail(key, f"expected an integer, got {_kind(x)}")
        if not lo <= x <= hi:
            self.fail(key, f"{x} is out of range [{lo}, {hi}]")
        return int(x)

    def string(self, x: Any, key: str, *, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(x, str):
            self.fail(key, f"expected a string, got {_kind(x)}")
        if choices is not None and x not in choices:
            self.fail(key, f"{x!r} is not one of {', '.join(choices)}")
        return x

    def boolean(self, x: Any, key: str) -> bool:
        if not isinstance(x, bool):
            self.fail(key, f"expected true or false, got {_kind(x)}")
        return x

    # --- numeric arrays --------------------------------------------------------------------------
    def numbers(self, x: Any, key: str, shape: tuple[int | None, ...], *, integer: bool = False) -> np.ndarray:
        """A finite numeric array of `shape` (None: any length, checked later)."""
        if not isinstance(x, list):
            self.fail(key, f"expected an array, got {_kind(x)}")
        if not x:
            a = np.zeros((0,) + tuple(0 if s is None else s for s in shape[1:]), dtype=np.int64 if integer else float)
        else:
            try:
                a = np.asarray(x)
            except (ValueError, OverflowError):
                self.fail(key, "expected a rectangular array of numbers")
            if a.dtype.kind not in ("iu" if integer else "iuf"):
                self.fail(key, f"expected {'integers' if integer else 'numbers'} only")
        if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
            want = " x ".join("N" if s is None else str(s) for s in shape)
            self.fail(key, f"expected an array of shape {want}, got {' x '.join(map(str, a.shape)) or 'a scalar'}")
        if integer:
            return a.astype(np.int64)
        a = a.astype(float)
        if not np.isfinite(a).all():
            bad = np.argwhere(~np.isfinite(a))[0]
            self.fail(f"{key}{''.join(f'[{int(i)}]' for i in bad)}", "not a finite number")
        return a

    def configurations(self, x: Any, key: str, n: int, *, min_rows: int = 1) -> np.ndarray:
        """(M, n) joint configurations, radians, M >= min_rows."""
        q = self.numbers(x, key, (None, n))
        if len(q) < min_rows:
            self.fail(key, f"expected at least {min_rows} configurations, got {len(q)}")
        return q

    def path(self, x: Any, key: str, n: int, resolution: float, *, min_rows: int = 2) -> np.ndarray:
        """A stored path: (M, n) radians, M >= min_rows, consecutive states at most `resolution`
        apart in every joint (the file format's promise: linear interpolation is enough)."""
        q = self.configurations(x, key, n, min_rows=min_rows)
        if len(q) > 1:
            step = np.abs(np.diff(q, axis=0))
            if step.max() > resolution + STEP_TOL:
                k, j = np.unravel_index(int(np.argmax(step)), step.shape)
                self.fail(f"{key}[{k + 1}]", f"joint {j + 1} moves {math.degrees(step[k, j]):.3g} deg from the previous "
                          f"state, more than the resolution {math.degrees(resolution):.3g} deg")
        return q

    # --- geometry --------------------------------------------------------------------------------
    def on_target(self, scenario: Scenario, q: np.ndarray, key: str, target: TaskPoint, what: str,
                  tol: float = TASK_TOL) -> None:
        """Every configuration (M, n) reaches `target` within `tol` (unitless task error)."""
        if not len(q):
            return
        err = task_errors_batch(scenario.robot, q, target)
        if not (err <= tol).all():  # NaN-safe
            k = int(np.argmax(np.where(np.isfinite(err), err, np.inf)))
            sub = f"[{k}]" if len(q) > 1 else ""
            self.fail(f"{key}{sub}", f"not on {what} (task error {err[k]:.3g} > {tol:g})")

    def same(self, a: np.ndarray, b: np.ndarray, key: str, what: str, tol: float = SAME_TOL) -> None:
        if a.shape != b.shape or not (np.abs(a - b) <= tol).all():
            self.fail(key, f"differs from {what}")


def compare_paths(stored: np.ndarray, regenerated: np.ndarray, key: str, tol: float = REGEN_TOL) -> Inconsistency | None:
    """None when a stored path equals its regeneration within `tol` (rad) in every joint."""
    if stored.shape != regenerated.shape:
        return Inconsistency(key, f"{len(stored)} states stored, the certificate regenerates {len(regenerated)}")
    gap = float(np.abs(stored - regenerated).max()) if stored.size else 0.0
    if not gap <= tol:
        return Inconsistency(key, f"differs from the path the certificate regenerates by {gap:.3g} rad (> {tol:g})")
    return None


@dataclass(frozen=True, kw_only=True, eq=False)
class CommonPart:
    """What every plan file has, validated."""

    layout: str  # "compact" or "full"
    method: str
    status: str
    scenario: Scenario
    path: np.ndarray | None  # (M, n) radians
    reason: str
    stats: dict
    timings_ms: dict


# (certificate or None, stored dense paths, inconsistencies)
ReadOut = tuple[object | None, dict[str, np.ndarray], list[Inconsistency]]


@dataclass(frozen=True)
class PlanMethod:
    """How one planning method's plan files are written and read.

    write(result, full) -> the method's keys of the file; read(data, reader, common) -> ReadOut,
    validating the method's keys (raise through `reader.fail`)."""

    statuses: tuple[str, ...]
    needs_path: tuple[str, ...]  # statuses whose files must carry a nominal path
    keys: tuple[str, ...]  # top-level keys of its certificate (other methods' files must not set them)
    write: Callable[[PlanResult, bool], dict]
    read: Callable[[dict, Reader, CommonPart], ReadOut]  # called only when the certificate is there
    required: tuple[str, ...] | None = None  # the keys every certificate has (default: all `keys`)

    def read_certificate(self, data: dict, r: Reader, c: CommonPart) -> ReadOut:
        """The certificate, or (None, the nominal path, what to report) when the file has none:
        a certified plan without one is inconsistent, another status with one is malformed."""
        required = self.keys if self.required is None else self.required
        absent = certificate_absent(data, c, required, r) if required else []
        if absent is None:
            return self.read(data, r, c)
        extra = [k for k in self.keys if k not in required and data.get(k) is not None]
        if extra:
            r.fail(extra[0], f"present, but the plan has no {c.method} certificate")
        return None, {} if c.path is None else {"nominal_path": c.path}, absent


def certificate_absent(data: dict, c: CommonPart, keys: tuple[str, ...], r: Reader) -> list[Inconsistency] | None:
    """None when the method's certificate keys are there to read; otherwise what to report."""
    present = [k for k in keys if data.get(k) is not None]
    if not PlanStatus(c.status).has_certificate:
        if present:
            r.fail(present[0], f"present, but the status is {c.status!r} (only certified and partial plans carry a "
                               f"certificate)")
        return []
    if not present:
        return [Inconsistency(keys[0], f"missing: a {c.status} {c.method} plan without its certificate")]
    for k in keys:
        r.obj(data, k, k)
    return None


def stated_resolution(x, key: str, c: CommonPart, r: Reader) -> float:
    """A certificate's `*_resolution_deg` (degrees in the file), which must be the scenario's
    collision resolution — a coarser one would let `verify` check paths more loosely. Radians."""
    deg = r.number(x, key, lo=0.0, lo_open=True)
    want = math.degrees(c.scenario.planner.collision_resolution)
    if abs(deg - want) > 1e-9 * max(1.0, want):
        r.fail(key, f"{deg:g} deg is not the scenario's collision resolution ({want:g} deg)")
    return math.radians(deg)
