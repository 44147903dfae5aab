"""What a viewer shows, independent of the backend (meshcat scene or matplotlib figure).

`ViewContent` gathers, from a scenario alone or from a plan of any method, everything drawn:
the scenario (robot, obstacles, start and goal task points), a start and a goal configuration,
the nominal path, the certificate (θs, window, surface), one failure with its recovery path,
the start and goal self-motion manifolds and the 3 joints of the joint-space projection.

`load_view(path)` reads a scenario TOML file or a plan JSON file (`ft-ompl plan --out`). Plan
files of any method are accepted as long as they carry `scenario`; everything else is optional:
`nominal_path` (the pre-failure path), `surface` + `window` (a certificate: recovery paths come
from `FailurePlan.recover`) and, for fixed-path methods such as Paredis–Khosla, per-failure
alternate trajectories under `alternates` (or `alternate_trajectories`): a list of objects with
`joint` (1-based), the failure moment as `t` (fraction of the nominal path's joint-space length)
or `index` (into `nominal_path`), and the trajectory as `path` (or `configurations`), radians
(read by `ft_ompl.viz.plan_alternates`). A failure of a plan with neither gets a recovery by
reduced-space replanning (`ft_ompl.viz.replanned`), marked as not certified.

Units: radians for configurations, the scenario's length unit for positions. Joint indices are
0-based in code, 1-based in files and printed text.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from ft_ompl.angles import nearest_representative, torus_distance
from ft_ompl.scenario.definition import Scenario, load_scenario
from ft_ompl.selfmotion.manifolds import TaskManifolds
from ft_ompl.checking.validation import point_at_fraction
from ft_ompl.plans.tolerance import coverage_fractions
from ft_ompl.viz.plan_alternates import AlternatePath, ViewError, read_alternates

__all__ = ["AlternatePath", "FailureView", "ViewContent", "ViewError", "load_view", "view_content",
           "view_from_plan_data", "shift_to_reference", "default_failure", "surface_web"]



@dataclass(frozen=True, kw_only=True, eq=False)
class FailureView:
    """One failure: `joint` (0-based) locks at `value` (rad) at fraction `t` of the nominal path.

    `before` is the nominal path up to the failure configuration (inclusive); `after` the path
    with the joint locked (from the failure configuration), or None when the plan has none.
    `source` says where `after` comes from: "certificate" (FailurePlan.recover), "plan file"
    (an alternate trajectory stored in the file; `valid` is then the viewer's own check: locked
    joint constant, collision free, ending on the goal), `replanned.REPLANNED_SOURCE` (plans
    without a certificate: reduced-space replanning, not certified; `valid` the same check) or "none". `targets` are free goal
    configurations with the joint locked (for plans without a recovery path), possibly empty."""

    t: float
    joint: int
    value: float
    configuration: np.ndarray
    before: np.ndarray
    after: np.ndarray | None
    valid: bool | None
    source: str
    note: str = ""
    targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    # a lock at speed (`view --lock-at-speed`): `time` s along the nominal trajectory, and the
    # run-time recovery's trajectory from there (braking at the limits first, then the recovery)
    time: float | None = None
    trajectory: object | None = None  # ft_ompl.runtime.trajectory.Trajectory
    braking_s: float = 0.0


@dataclass(frozen=True, kw_only=True, eq=False)
class ViewContent:
    """Everything a viewer draws. Arrays are radians, (N, n)."""

    scenario: Scenario
    source: str  # file name or "<result>"
    method: str | None  # None: a scenario without a plan
    status: str | None
    reason: str
    path: np.ndarray | None  # nominal path
    start_config: np.ndarray | None  # nominal start, or a free IK solution of the start
    goal_config: np.ndarray | None
    plan: object | None  # ft_ompl.methods.surface.planner.FailurePlan (certified surface plans)
    failure: FailureView | None
    alternates: tuple[AlternatePath, ...]
    start_manifolds: TaskManifolds | None
    goal_manifolds: TaskManifolds | None
    joints: tuple[int, int, int]  # 0-based joints of the joint-space projection
    notes: tuple[str, ...] = ()
    trajectory: object | None = None  # ft_ompl.runtime.trajectory.Trajectory of the nominal path: the animation's clock
    tolerance: object | None = None  # ft_ompl.plans.tolerance.Tolerance of a partial plan

    def covered_joints(self) -> np.ndarray | None:
        """A partial plan: per nominal-path state, how many failure-prone joints a lock of which
        is recovered there (the tolerated ones everywhere; each other joint where the nearest of
        its sampled states was recovered). None for any other plan."""
        if self.tolerance is None or self.path is None or len(self.path) < 2:
            return None
        seg = np.linalg.norm(np.diff(self.path, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)]) / max(float(seg.sum()), 1e-300)
        count = np.full(len(self.path), len(self.tolerance.tolerated()))
        for u in self.tolerance.untolerated:
            if u.checked < 1:
                continue
            grid = coverage_fractions(u.checked)
            nearest = grid[np.abs(s[:, None] - grid[None, :]).argmin(axis=1)]
            at = np.asarray(u.recovered_at, dtype=float)
            count += (np.abs(nearest[:, None] - at[None, :]) < 1e-9).any(axis=1) if at.size else 0
        return count

    @property
    def robot(self):
        return self.scenario.robot

    @property
    def title(self) -> str:
        what = "scenario (no plan)" if self.method is None else f"{self.method} plan, {self.status}"
        return f"{self.scenario.name}: {what}"

    def joint_space_reference(self, which: str) -> np.ndarray | None:
        """The configuration the start ("start") or goal ("goal") manifold curves are shifted
        to (modulo 2π per wrapping joint): θs and the window when certified, else the path ends."""
        if which == "start":
            if self.plan is not None:
                return self.plan.theta_s
            return self.start_config
        if self.plan is not None:
            return self.plan.surface.samples[0]
        return self.goal_config

    def manifold_curves(self, which: str) -> list[tuple[np.ndarray, np.ndarray]]:
        """[(samples (N, n), free (N,))] of the start or goal manifolds, each curve shifted by
        multiples of 2π in wrapping joints so it passes next to `joint_space_reference`."""
        tm = self.start_manifolds if which == "start" else self.goal_manifolds
        if tm is None:
            return []
        ref = self.joint_space_reference(which)
        wraps = self.robot.wraps
        out = []
        for m, free in zip(tm.manifolds, tm.free):
            pts = m.closed_samples()
            ok = np.concatenate([free, free[:1]]) if m.closed else free
            out.append((pts if ref is None else shift_to_reference(pts, ref, wraps), np.asarray(ok, dtype=bool)))
        return out


def shift_to_reference(samples: np.ndarray, reference: np.ndarray, wraps: np.ndarray) -> np.ndarray:
    """The curve `samples` (N, n) shifted as a whole, by multiples of 2π in wrapping joints, so its
    sample nearest to `reference` on the torus becomes the representative nearest `reference`."""
    samples = np.asarray(samples, dtype=float)
    if not len(samples) or not np.any(wraps):
        return samples
    k = int(np.argmin(torus_distance(samples, reference, wraps)))
    shift = nearest_representative(samples[k], reference, wraps) - samples[k]
    return samples + np.round(shift / (2 * math.pi)) * (2 * math.pi)


def surface_web(plan, lines: int = 24) -> list[np.ndarray]:
    """u-lines (paths S(·, v)) and v-lines (S(u, ·) for u = ¼, ½, ¾) of the failure surface."""
    s = plan.surface
    paths = s.sample_paths(plan.resolution)
    step = max(1, len(paths) // lines)
    web = paths[::step] + ([paths[-1]] if (len(paths) - 1) % step else [])
    if len(s.v) > 1:
        v = np.linspace(0.0, 1.0, 96)
        for u in (0.25, 0.5, 0.75):
            web.append(s.evaluate(np.full(len(v), u), v))
    return web


# --- building the content ---------------------------------------------------------------------


def _joints(joints: Sequence[int] | None, n: int) -> tuple[int, int, int]:
    if joints is None:
        return (0, 1, 2)
    joints = tuple(int(j) for j in joints)
    if len(joints) != 3 or len(set(joints)) != 3 or not all(0 <= j < n for j in joints):
        raise ViewError(f"the projection needs three different joint numbers between 1 and {n}")
    return joints  # type: ignore[return-value]


def _trace(scenario: Scenario) -> tuple[TaskManifolds, TaskManifolds]:
    from ft_ompl.plans.validator import make_validator
    from ft_ompl.selfmotion.scenario_manifolds import scenario_manifolds

    found = scenario_manifolds(scenario, make_validator(scenario, conservative=False))
    return found.start, found.goal


def _cheap_to_trace(scenario: Scenario) -> bool:
    """Planar 3R arms have closed-form manifolds (milliseconds); others are traced on request."""
    robot = scenario.robot
    return robot.is_planar and robot.n == 3


def _ik_configuration(scenario: Scenario, target, reference: np.ndarray | None, seed: int) -> np.ndarray | None:
    """A free IK solution of `target` within the limits (nearest to `reference` if given)."""
    from ft_ompl.robot.kinematics import solve_ik_batch
    from ft_ompl.plans.validator import make_validator

    robot = scenario.robot
    rng = np.random.default_rng(seed)
    lo = np.where(robot.wraps, -math.pi, robot.limits[:, 0])
    hi = np.where(robot.wraps, math.pi, robot.limits[:, 1])
    seeds = rng.uniform(lo, hi, (64, robot.n))
    q, ok, _ = solve_ik_batch(robot, target, seeds, tol=1e-10, max_iterations=100, clamp_to_limits=True)
    q = q[ok & robot.within_limits(q)]
    if not len(q):
        return None
    free = make_validator(scenario, conservative=False).states_valid(q)
    pool = q[free] if free.any() else q
    if reference is None:
        return pool[int(np.argmin(np.linalg.norm(pool, axis=1)))]
    return pool[int(np.argmin(torus_distance(pool, reference, robot.wraps)))]


def _free_sample(tm: TaskManifolds | None, reference: np.ndarray | None, wraps: np.ndarray) -> np.ndarray | None:
    if tm is None:
        return None
    pts = [m.samples[f] for m, f in zip(tm.manifolds, tm.free) if f.any()]
    if not pts:
        return None
    pool = np.vstack(pts)
    if reference is None:
        return pool[0]
    return pool[int(np.argmin(torus_distance(pool, reference, wraps)))]


def default_failure(robot, path: np.ndarray, alternates: Sequence[AlternatePath] = ()) -> tuple[float, int]:
    """The failure shown when none is asked for: the first alternate trajectory of the file, or
    halfway along the path, the failure-prone joint that moves most along the nominal path."""
    if alternates:
        return alternates[0].t, alternates[0].joint
    prone = list(robot.failure_prone) or list(range(robot.n))
    motion = np.ptp(path, axis=0) if len(path) else np.zeros(robot.n)
    return 0.5, max(prone, key=lambda j: motion[j])


def _failure_view(scenario: Scenario, path: np.ndarray, plan, alternates: Sequence[AlternatePath], t: float,
                  joint: int, goal_manifolds: TaskManifolds | None, plan_result=None,
                  replan_budget: float | None = None) -> FailureView:
    robot = scenario.robot
    if not 0.0 <= t <= 1.0:
        raise ViewError(f"the failure time must be a fraction of the path in [0, 1], got {t:g}")
    if not 0 <= joint < robot.n:
        raise ViewError(f"the failed joint must be between 1 and {robot.n}, got {joint + 1}")
    note = "" if joint in robot.failure_prone else f"joint {joint + 1} is not failure prone in this scenario"
    if plan is not None:
        rec = plan.recover(t, joint)
        q = rec.configurations
        k = point_at_fraction(path, t)[1]
        before = np.vstack([path[: k + 1], q[:1]])
        why = "" if rec.valid else f"recovery invalid: {rec.reason}"
        return FailureView(t=t, joint=joint, value=rec.value, configuration=q[0], before=before,
                           after=q if len(q) > 1 else None, valid=rec.valid, source="certificate",
                           note="; ".join(x for x in (note, why) if x))
    q_fail, k = point_at_fraction(path, t)
    before = np.vstack([path[: k + 1], q_fail[None]])
    mine = [a for a in alternates if a.joint == joint]
    if mine:
        alt = min(mine, key=lambda a: abs(a.t - t))
        q = alt.configurations
        k2 = point_at_fraction(path, alt.t)[1]
        before = np.vstack([path[: k2 + 1], q[:1]])
        valid, why = _check_alternate(scenario, q, joint)
        return FailureView(t=alt.t, joint=joint, value=float(q[0, joint]), configuration=q[0], before=before,
                           after=q if len(q) > 1 else None, valid=valid, source="plan file",
                           note="; ".join(x for x in (note, why) if x))
    targets = np.zeros((0, robot.n))
    if goal_manifolds is not None:
        from ft_ompl.plans.validator import make_validator
        from ft_ompl.selfmotion.post_failure import post_failure_configurations

        targets = post_failure_configurations(robot, scenario.goal, goal_manifolds.manifolds, joint,
                                              float(q_fail[joint]), make_validator(scenario, conservative=False),
                                              reference=q_fail)
    why = "this plan has no certificate, so no recovery path"
    if alternates:
        why = f"the plan file has no alternate trajectory for joint {joint + 1}"
    why += f"; {len(targets)} free goal configuration(s) with the joint locked" if goal_manifolds is not None else ""
    if replan_budget is not None and plan_result is not None and getattr(plan_result, "certificate", None) is None:
        from ft_ompl.viz.replanned import REPLANNED_SOURCE, replan_recovery  # OMPL only for such plans

        found = replan_recovery(plan_result, q_fail, joint, replan_budget)
        if found.path is not None:
            valid, bad = _check_alternate(scenario, found.path, joint, "the replanned recovery")
            return FailureView(t=t, joint=joint, value=float(q_fail[joint]), configuration=q_fail, before=before,
                               after=found.path, valid=valid, source=REPLANNED_SOURCE, targets=targets,
                               note="; ".join(x for x in (note, "recovery " + found.reason, bad) if x))
        why = f"this plan has no certificate and {found.reason}"
    return FailureView(t=t, joint=joint, value=float(q_fail[joint]), configuration=q_fail, before=before, after=None,
                       valid=None, source="none", note="; ".join(x for x in (note, why) if x), targets=targets)


def _lock_at_speed_view(scenario: Scenario, path: np.ndarray, plan_result, trajectory, time: float,
                        joint: int) -> FailureView:
    """A lock at `time` s along the nominal trajectory, at its velocity: the run-time recovery
    (`ft_ompl.runtime.recovery`), which brakes at the acceleration limits and then recovers."""
    from ft_ompl.runtime.recovery import RecoveryInputError, recover_from
    from ft_ompl.runtime.trajectory import braking

    robot = scenario.robot
    if trajectory is None or plan_result is None:
        raise ViewError("a lock at speed needs the plan's trajectory: plan with --trajectory")
    if not 0 <= joint < robot.n:
        raise ViewError(f"the failed joint must be between 1 and {robot.n}, got {joint + 1}")
    if not 0.0 <= time <= trajectory.duration:
        raise ViewError(f"the lock time must be in [0, {trajectory.duration:.4g}] s (the trajectory), got {time:g}")
    holder = plan_result
    if getattr(plan_result, "trajectory", None) is not trajectory:
        import copy

        holder = copy.copy(plan_result)
        holder.trajectory = trajectory
    try:
        rec = recover_from(holder, joint, time=time)
    except RecoveryInputError as exc:
        raise ViewError(f"no recovery from a lock at t = {time:g} s: {exc}") from None
    q, v = trajectory.at(time)
    v[joint] = 0.0
    stop = braking(q, v, trajectory.limits)
    k = int(np.searchsorted(trajectory.t, time, side="right"))
    before = np.vstack([trajectory.q[:k], q[None]])
    note = "" if joint in robot.failure_prone else f"joint {joint + 1} is not failure prone in this scenario"
    speed = float(np.degrees(np.abs(v).max()))
    said = f"locked at {speed:.0f} deg/s: braking {stop.duration:.2f} s, then recovery {rec.status}"
    why = said + (f" ({rec.reason})" if rec.reason else "")
    source = {"certified": "certificate", "replanned": "run-time replanning"}.get(rec.status, "braking only")
    found = rec.found  # nothing found: the braking motion alone is shown, where it goes
    return FailureView(t=point_fraction(path, q), joint=joint, value=float(q[joint]), configuration=q, before=before,
                       after=rec.path if found else stop.q, valid=found, source=source,
                       note="; ".join(x for x in (note, why) if x), time=time,
                       trajectory=rec.trajectory if found else stop, braking_s=stop.duration)


def point_fraction(path: np.ndarray, q: np.ndarray) -> float:
    """The fraction of the path's joint-space length at its state nearest q."""
    lengths = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    k = int(np.argmin(np.abs(path - q).max(axis=1)))
    return float(lengths[k] / lengths[-1]) if lengths[-1] > 0 else 0.0


def _check_alternate(scenario: Scenario, q: np.ndarray, joint: int,
                     what: str = "the alternate trajectory") -> tuple[bool, str]:
    """The viewer's own check of a stored alternate trajectory: the joint stays locked, the
    polyline is collision free and within limits (at the scenario's resolution), it ends on the goal."""
    from ft_ompl.robot.kinematics import task_errors_batch
    from ft_ompl.plans.validator import make_validator

    if np.ptp(q[:, joint]) > 1e-9:
        return False, f"{what} moves the locked joint {joint + 1}"
    if not make_validator(scenario, conservative=False).check_polyline(q):
        return False, f"{what} collides or leaves the limits"
    if float(task_errors_batch(scenario.robot, q[-1:], scenario.goal)[0]) > 1e-6:
        return False, f"{what} does not end on the goal"
    return True, ""


def view_content(scenario: Scenario, result=None, *, source: str = "<result>", failure: tuple[float, int] | None = None,
                 show_failure: bool = True, joints: Sequence[int] | None = None, manifolds: bool | None = None,
                 alternates: Sequence[AlternatePath] = (), method: str | None = None, status: str | None = None,
                 reason: str = "", path: np.ndarray | None = None, plan=None, trajectory=None, plan_result=None,
                 replan_budget: float | None = 1.0, lock_at_speed: tuple[float, int] | None = None) -> ViewContent:
    """Content of a scenario and, optionally, a plan (`result`: a `PlanResult`, or give `method`,
    `status`, `path`, `plan` (its certificate) and `alternates` for plan files).

    `failure` = (t, joint 0-based); default (with `show_failure`): see `default_failure`, for
    plans with a recovery (certified surface plans, files with alternates). `manifolds`: trace the
    start and goal manifolds (None: when the plan carries them or they are cheap to trace).
    A failure of a plan without a certificate (`plan_result` or `result`, a `PlanResult`) gets a
    recovery by reduced-space replanning within `replan_budget` s (None: none), not certified.
    `lock_at_speed` = (time s along the nominal trajectory, joint 0-based): instead of `failure`,
    a lock at the trajectory's velocity, braking and the run-time recovery (`_lock_at_speed_view`)."""
    robot = scenario.robot
    joints3 = _joints(joints, robot.n)
    ms = mg = None
    notes: list[str] = []
    if result is not None:
        method, status, reason = result.method, result.status.value, result.reason
        path, plan = result.path, result.certificate
        ms, mg = result.start_manifolds, result.goal_manifolds
        trajectory = getattr(result, "trajectory", None)
        plan_result = result
    # Any certificate recovers (surface level sets, fixed-path alternate trajectories); only a
    # failure-surface certificate has a surface to draw.
    certificate = plan if hasattr(plan, "recover") else None
    plan = plan if hasattr(plan, "surface") else None
    if (ms is None or mg is None) and (manifolds or (manifolds is None and _cheap_to_trace(scenario))):
        ms, mg = _trace(scenario)
    if manifolds is False:
        ms = mg = None
    if path is not None and len(path) == 0:
        path = None
    if path is not None:
        start_config, goal_config = path[0], path[-1]
    else:
        start_config = _free_sample(ms, None, robot.wraps)
        if start_config is None:
            start_config = _ik_configuration(scenario, scenario.start, None, scenario.planner.seed)
        goal_config = _free_sample(mg, start_config, robot.wraps)
        if goal_config is None:
            goal_config = _ik_configuration(scenario, scenario.goal, start_config, scenario.planner.seed + 1)
        if start_config is None:
            notes.append("no inverse-kinematics solution of the start was found within the limits")
        if goal_config is None:
            notes.append("no inverse-kinematics solution of the goal was found within the limits")
    fv = None
    if path is not None and len(path) >= 2:
        if lock_at_speed is not None:
            fv = _lock_at_speed_view(scenario, path, plan_result, trajectory, float(lock_at_speed[0]),
                                     int(lock_at_speed[1]))
            notes.append(fv.note)
        elif failure is None and show_failure and (certificate is not None or alternates):
            failure = default_failure(robot, path, alternates)
        if failure is not None and fv is None:
            fv = _failure_view(scenario, path, certificate, alternates, float(failure[0]), int(failure[1]), mg,
                               plan_result, replan_budget)
            if fv.note:
                notes.append(fv.note)
    elif failure is not None:
        notes.append("no nominal path: the failure is not shown")
    return ViewContent(scenario=scenario, source=source, method=method, status=status, reason=reason, path=path,
                       start_config=start_config, goal_config=goal_config, plan=plan, failure=fv,
                       alternates=tuple(alternates), start_manifolds=ms, goal_manifolds=mg, joints=joints3,
                       notes=tuple(notes), trajectory=trajectory if path is not None else None,
                       tolerance=getattr(plan_result, "tolerance", None))


# --- reading files ------------------------------------------------------------------------------


def view_from_plan_data(data: dict, *, origin: str = "<plan>", **kw) -> ViewContent:
    """Content of a plan file's data, any method (see the module docstring). The file is read
    and validated by `ft_ompl.planfile.format.read_plan_data` (a bad file raises `ViewError` naming the
    key); stored paths its certificate does not regenerate are shown, with a note."""
    from ft_ompl.planfile.format import read_plan_data

    if not isinstance(data, dict) or not isinstance(data.get("scenario"), dict):
        raise ViewError(f"{origin}: malformed plan file: scenario: no 'scenario' object")
    try:
        plan_file = read_plan_data(data, origin=origin)
    except ValueError as exc:
        raise ViewError(str(exc)) from None
    result = plan_file.result
    path = result.path

    alternates = read_alternates(data, path, result.scenario.robot.n, origin)
    content = view_content(result.scenario, None, source=origin, method=result.method, status=result.status.value,
                           reason=result.reason, path=path, plan=result.certificate, alternates=alternates,
                           trajectory=result.trajectory, plan_result=result, **kw)
    if plan_file.inconsistencies:
        first = plan_file.inconsistencies[0]
        more = len(plan_file.inconsistencies) - 1
        note = f"inconsistent plan file: {first.key}: {first.why}" + (f" (and {more} more)" if more else "")
        content = replace(content, notes=(note, *content.notes))
    return content


def load_view(path: str | Path, **kw) -> ViewContent:
    """Content of a scenario TOML file or a plan JSON file (chosen by content, not by suffix).

    Keyword arguments are those of `view_content`. Raises `ViewError` or `ScenarioError` with a
    one-line message naming the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ViewError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ViewError(f"{path}: cannot read the file ({exc.__class__.__name__})") from None
    stripped = text.lstrip()
    if stripped.startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ViewError(f"{path}: not valid JSON ({exc})") from None
        return view_from_plan_data(data, origin=str(path), **kw)
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        raise ViewError(f"{path}: neither a scenario (TOML) nor a plan file (JSON)") from None
    scenario = load_scenario(path)
    return view_content(scenario, None, source=str(path), **kw)
