"""`MethodRecord`: everything the rest of the package needs to know about one planning method,
in one record (docs/design.md §17). Each method's folder builds its record in `record.py`;
`ft_ompl.methods.registry` collects them. Nothing outside the registry dispatches on a
method's name or its certificate's class: it asks the record.

Two fields name code instead of holding it, as "module:function" strings resolved when used:
the method's OMPL planner (the adapters sit above the computational core, which reads plan
files without OMPL) and its own figure (the viewers sit above the methods). Everything else is
plain core code of the method's folder.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

if TYPE_CHECKING:  # annotations only
    from ft_ompl.checking.validation import PathValidator
    from ft_ompl.plans.reader import PlanMethod
    from ft_ompl.plans.certificate import Certificate
    from ft_ompl.plans.result import PlanResult
    from ft_ompl.plans.certified_path import CertificateHook
    from ft_ompl.scenario.definition import Scenario

__all__ = ["MethodRecord", "StudyFields", "resolve"]


def resolve(reference: str) -> Callable[..., Any]:
    """The function a "module:function" reference names (imported on first use)."""
    module, _, name = reference.partition(":")
    return getattr(importlib.import_module(module), name)


@dataclass(frozen=True, kw_only=True)
class StudyFields:
    """What the study records of a method's result, under `prefix`: `{prefix}_status`,
    `{prefix}_found` (certified; with `found_is_path`, any path), `{prefix}_{status}` for each of
    `flags` (a bool), then each of `fields`: record key -> "stats.KEY" or "timings.KEY" of the
    plan (None when the plan has no such entry)."""

    prefix: str
    fields: dict[str, str]
    flags: tuple[str, ...] = ()
    found_is_path: bool = False


@dataclass(frozen=True, kw_only=True)
class MethodRecord:
    """One planning method.

    - `name`, `summary`: the `--method` value and one line on what it does;
    - `planner`: "module:function" of plan(scenario, setup, time_limit, clock) -> PlanResult, run
      on an `ft_ompl.ompl_bridge.setup.ScenarioSetup` (seconds; clock "wall" or "cpu");
    - `codec`: its plan-file keys, writer and reader (`ft_ompl.plans.reader.PlanMethod`);
    - `warm_up`: warm_up(scenario) calls the method's own compiled kernels once (beyond the
      validator and tracer every method shares), before any planner's clock starts;
    - `runtime_hook`: the certified recovery from a measured configuration
      (`ft_ompl.plans.certified_path.CertificateHook`), `runtime_warm_up(context)` what it
      prepares once per plan;
    - `recheck`: recheck(certificate, validator) -> (ok, why), the regenerated certificate's own
      paths re-checked by `verify`; `continuum_paths(certificate, validator)` the (label, path)
      pairs a continuum claim covers beyond the nominal path, `continuum_cells(certificate,
      validator)` -> (cells checked, first failing cell or None) for claims between paths;
    - `describe(result)`: the lines `ft-ompl plan` prints about what the method did;
    - `study_fields`: what its study record holds (`StudyFields`), or `study_recorder(rec, steps,
      result, setup, before, identity, index)` where that needs more than the plan (neither:
      status, time and scalar stats under its name); `study_injection_prefix`: the study
      injects faults into its plans and records them under this prefix; `draws_ompl_random`:
      the study re-seeds OMPL before running it;
    - `cli_options`: the `ft-ompl plan` options only this method takes;
    - `task_kinds`: the task kinds (`TaskKind` values) it plans (`check_task` says why not);
      `any_redundancy`: it plans tasks that leave r >= 2 (else r = 1 only);
    - `figure`: "module:function" of its own figure, plot(result, path) (None: the generic one).
    """

    name: str
    summary: str
    planner: str
    codec: PlanMethod
    describe: Callable[[PlanResult], list[str]]
    warm_up: Callable[[Scenario], None] | None = None
    runtime_hook: CertificateHook | None = None
    runtime_warm_up: Callable[[Any], None] | None = None
    recheck: Callable[[Certificate, PathValidator], tuple[bool, str]] | None = None
    continuum_paths: Callable[[Certificate, PathValidator], list[tuple[str, np.ndarray]]] | None = None
    continuum_cells: Callable[[Certificate, PathValidator], tuple[int, int | None]] | None = None
    study_fields: StudyFields | None = None
    study_recorder: Callable[..., None] | None = None
    study_injection_prefix: str | None = None
    draws_ompl_random: bool = False
    cli_options: tuple[str, ...] = ()
    figure: str | None = None
    task_kinds: tuple[str, ...] = ("planar", "position", "axis", "pose")
    any_redundancy: bool = False  # it plans tasks that leave r >= 2 too (on sampled self-motion sets)

    def check_task(self, scenario: Scenario) -> str | None:
        """Why this method cannot plan the scenario's task, or None: its kind, or the redundancy
        it leaves (a method built on traced self-motion curves needs r = 1)."""
        robot = scenario.robot
        kind = robot.task.value
        if kind not in self.task_kinds:
            return (f"the {self.name} method plans {', '.join(self.task_kinds)} tasks, not {kind} tasks "
                    "(choose another --method)")
        if robot.r == 0:
            return (f"this {kind} task on {robot.n} joints leaves no redundancy (r = 0): no self-motion to tolerate "
                    "a lock")
        if robot.r != 1 and not self.any_redundancy:
            return (f"the {self.name} method needs one redundant degree of freedom (r = 1); this {kind} task on "
                    f"{robot.n} joints leaves r = {robot.r}: use --method lazy")
        return None

    def plan(self, scenario: Scenario, setup: Any, time_limit: float, clock: str = "wall") -> PlanResult:
        """Run the method's OMPL planner on a setup (see `planner`)."""
        return resolve(self.planner)(scenario, setup, time_limit, clock)
