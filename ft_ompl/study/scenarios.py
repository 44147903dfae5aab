"""What a study runs (docs/design.md §10, §16): its specification and its seeded scenarios.

Protocol of the planar study (robot "planar3r"): a planar 3R with links of 100 and disks of
diameter 40 (`random_planar_scenario`); for every obstacle count c and index k < per_count,
scenario (c, k) is drawn from its own generator `SeedSequence([seed, c, k])`, so a scenario
never depends on which worker ran it, in what order, or how many scenarios per count were asked
for. The spatial study (robot "pa10", "panda" or "iiwa") draws table-top scenes the same way
from `SeedSequence([seed, robot_id, c, k])` (`ft_ompl.study.spatial`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ft_ompl.scenario.definition import Scenario

__all__ = ["STUDY_FORMAT", "STUDY_METHODS", "DEFAULT_STUDY_METHODS", "STUDY_ROBOTS", "PLANAR_ROBOT", "METHOD_BUDGETS",
           "StudySpec", "parse_counts", "study_scenario"]

STUDY_FORMAT = "ft_ompl.study/2"  # /2: CPU-time budgets
STUDY_METHODS = ("surface", "pk", "grid", "lazy", "rrtconnect")
# The grid (exact failure tolerance, about 0.5 s of CPU a scenario) and lazy recoverability are
# asked for by name.
DEFAULT_STUDY_METHODS = ("surface", "pk", "rrtconnect")
PLANAR_ROBOT = "planar3r"
STUDY_ROBOTS = (PLANAR_ROBOT, "pa10", "panda", "iiwa")
# Budget fields of the methods with their own budget; the others get `time_limit`.
METHOD_BUDGETS = {"pk": "pk_time_limit", "grid": "grid_time_limit", "lazy": "lazy_time_limit"}


@dataclass(frozen=True, kw_only=True)
class StudySpec:
    """What to run. Times in seconds.

    counts: obstacle counts; per_count: scenarios per count; seed: the study seed;
    methods: subset of `STUDY_METHODS`; time_limit: planning budget of the surface method and
    of RRTConnect, in CPU seconds of the worker (so a busy machine changes no outcome, only the
    wall time); pk_time_limit: the
    baseline's budget (its work is bounded, P · e · |F| tracking steps, so the default only
    guards against the pathological);
    injections / injection_time_limit: fault injection of the RRTConnect plan (CPU seconds per
    recovery); grid_time_limit: the grid method's budget for further maps while undecided;
    lazy_time_limit: lazy recoverability's budget; robot: "planar3r" (the planar study of
    section 10) or a spatial arm of section 16 ("pa10", "panda", "iiwa"; the grid method is
    planar only); task: for a spatial arm, the kind of task its scenes' poses are planned as
    ("pose", "axis", "position": the same scenes; methods that cannot plan the task's redundancy
    are skipped, and their record says why); best_effort: where surface, pk or lazy plans no
    path tolerating every failure-prone joint, the plan tolerating the largest set they can
    (`ft_ompl.protection.best_effort`, each smaller set within the method's budget), its stated
    coverage of the other joints and, with injections, that coverage measured by injection.
    """

    counts: tuple[int, ...]
    per_count: int
    seed: int
    methods: tuple[str, ...] = DEFAULT_STUDY_METHODS
    time_limit: float = 2.0
    pk_time_limit: float = 30.0
    injections: int = 20
    injection_time_limit: float = 0.05
    grid_time_limit: float = 10.0
    lazy_time_limit: float = 2.5
    robot: str = PLANAR_ROBOT
    geometry: str | None = None  # a URDF arm's collision geometry ("urdf", "capsules"; None: its default)
    task: str = "pose"  # spatial scenes: the task kind their tool-down poses are planned as
    best_effort: bool = False  # best protection where a method tolerates not every failure-prone joint

    def __post_init__(self) -> None:
        bad = [m for m in self.methods if m not in STUDY_METHODS]
        if bad:
            raise ValueError(f"unknown method(s) {', '.join(bad)}; choose from {', '.join(STUDY_METHODS)}")
        if not self.methods:
            raise ValueError("no method to run")
        if self.robot not in STUDY_ROBOTS:
            raise ValueError(f"unknown study robot {self.robot!r}; choose from {', '.join(STUDY_ROBOTS)}")
        if "grid" in self.methods and self.robot != PLANAR_ROBOT:
            raise ValueError(f"the grid method is planar only (planar 3R arms); leave it out of the methods "
                             f"for robot {self.robot}")
        if self.geometry is not None and (self.geometry not in ("urdf", "capsules") or self.robot != "panda"):
            raise ValueError("--geometry (urdf or capsules) goes with a URDF arm of the study (panda)")
        if self.task not in ("pose", "axis", "position"):
            raise ValueError(f"unknown task kind {self.task!r}; choose from pose, axis, position")
        if self.task != "pose" and self.robot == PLANAR_ROBOT:
            raise ValueError("--task goes with a spatial robot (the planar study's task is a point)")
        if self.per_count < 1 or not self.counts or min(self.counts) < 0:
            raise ValueError("need at least one scenario and obstacle counts >= 0")
        if min(self.time_limit, self.pk_time_limit, self.injection_time_limit, self.grid_time_limit,
               self.lazy_time_limit) <= 0 \
                or self.injections < 0:
            raise ValueError("time limits must be > 0 and injections >= 0")

    def identity(self) -> dict:
        """What a resumed run must share with the database (counts and per_count may change:
        scenario (c, k) is the same in every study of this identity)."""
        d = asdict(self)
        del d["counts"], d["per_count"]
        # Budgets of methods not run, and the planar robot, are left out, so databases of
        # studies from before those fields still resume.
        for method in ("grid", "lazy"):
            if method not in self.methods:
                del d[METHOD_BUDGETS[method]]
        if self.robot == PLANAR_ROBOT:
            del d["robot"]
        if self.geometry is None:  # studies from before the choice existed still resume
            del d["geometry"]
        if self.task == "pose":  # likewise
            del d["task"]
        if not self.best_effort:
            del d["best_effort"]
        d["methods"] = list(self.methods)
        d["format"] = STUDY_FORMAT
        return d

    def tasks(self) -> list[tuple[int, int]]:
        return [(c, k) for c in self.counts for k in range(self.per_count)]


def parse_counts(text: str) -> tuple[int, ...]:
    """'0:20:2' (start:stop:step, stop included), '0:20' (step 1) or '0,4,8'."""
    try:
        if ":" in text:
            parts = [int(p) for p in text.split(":")]
            if len(parts) not in (2, 3):
                raise ValueError
            start, stop, step = parts[0], parts[1], parts[2] if len(parts) == 3 else 1
            if step <= 0 or stop < start:
                raise ValueError
            counts = tuple(range(start, stop + 1, step))
        else:
            counts = tuple(int(p) for p in text.split(","))
    except ValueError:
        raise ValueError(f"obstacle counts {text!r}: expected START:STOP:STEP (stop included) or a list like 0,4,8") from None
    if not counts or min(counts) < 0:
        raise ValueError(f"obstacle counts {text!r}: expected counts >= 0")
    return tuple(sorted(set(counts)))


def study_scenario(seed: int, count: int, index: int, *, time_limit: float = 120.0,
                   robot: str = PLANAR_ROBOT) -> Scenario:
    """Scenario (count, index) of a study with this seed and robot (docs/design.md §10, §16). Its planner time limit is only a wall-clock safety net: the study budgets each method
    in CPU time."""
    if robot != PLANAR_ROBOT:
        from ft_ompl.study.spatial import spatial_scenario

        return spatial_scenario(robot, seed, count, index, planner={"time_limit_s": float(time_limit)}).scenario
    from ft_ompl.scenario.definition import random_planar_scenario  # pinocchio: not needed to read a study

    seq = np.random.SeedSequence([int(seed), int(count), int(index)])
    planner_seed = int(seq.generate_state(1)[0] % (2**31 - 1))
    rng = np.random.default_rng(seq)
    return random_planar_scenario(rng, int(count), planner={"seed": planner_seed, "time_limit_s": float(time_limit)},
                                  name=f"study-s{seed}-c{count}-k{index}")
