"""A second process that compiles part of a plan's kernels while this one compiles the rest.

On an empty kernel cache a first `ft-ompl plan` spends most of its time in numba compiling, one
kernel after the other, on one core. Compiling is pure CPU work and the kernels are cached on
disk (`ft_ompl.kernels.cache`), so a second process can compile some of them into the same cache
while this one compiles the others; this process then loads the helper's kernels from the cache
instead of compiling them. Which warm-up steps the helper takes is `kernel_warmup.HELPER_STEPS`.

- `start_helper(scenario file, ...)` starts it (`python -m ft_ompl.methods.warmup`), early in a
  command so that its start-up overlaps this process's imports; it returns None, and nothing is
  started, when a helper cannot pay: the install compiled the kernels ahead of time
  (`ft_ompl.kernels.ahead_of_time`), fewer than two CPUs or no idle one (the load average;
  `FT_OMPL_WARMUP_HELPER=1` starts one anyway), `FT_OMPL_WARMUP_HELPER=0`, numba's JIT
  disabled, or this scenario file's kernels already warmed up once on this cache (a marker file
  in the cache folder, keyed by the scenario file, the method and every ft_ompl source file's
  size and time stamp, so a changed kernel starts a helper again).
- `kernel_warmup.warm_up(..., helper=...)` runs this process's steps, waits for the helper's
  "done <step>" lines where a step needs what the helper compiles first, then for its "done
  all", and then warms up everything as without a helper (which now only loads from the cache:
  the outcome does not depend on the helper, only the time does). If this process compiled
  nothing (the cache was warm after all), the helper is stopped instead of waited for.

This module imports nothing heavy: `start_helper` runs before numba or OMPL are imported (asking
whether the ahead-of-time module is there imports it, and with it numpy, which the command
imports next anyway).
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import threading
import time
from importlib import metadata
from pathlib import Path

from ft_ompl.kernels.cache import cache_dir

__all__ = ["WarmUpHelper", "start_helper", "ENV_SWITCH", "ALL"]

ENV_SWITCH = "FT_OMPL_WARMUP_HELPER"  # "0": never start a helper; "1": whenever the cache is cold
ALL = "all"  # the helper's last line, "done all": every step's kernels are in the cache
_PACKAGE = Path(__file__).resolve().parent.parent  # the ft_ompl package: every source file keys the marker
_WAIT_S = 300.0  # a helper slower than this is left behind: this process compiles what is missing


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _idle_cpu() -> bool:
    """A CPU to spare: at least two, and the last minute's load leaves one of them free (two
    compiling processes on a busy machine only take turns, each paying its own start-up)."""
    cpus = _cpus()
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # Windows
        load = 0.0
    return cpus >= 2 and load <= cpus - 0.5


def _ahead_of_time() -> bool:
    """The helper's steps run ahead-of-time code (`ft_ompl.kernels.ahead_of_time`): nothing for it
    to compile."""
    from ft_ompl.kernels.ahead_of_time import compiled_module

    return compiled_module() is not None


def _marker(scenario: Path, method: str, conservative: bool | None) -> Path:
    """The file that says this scenario's kernels were warmed up once on this cache."""
    st = scenario.stat()
    sources = sorted((str(p.relative_to(_PACKAGE)), p.stat().st_size, p.stat().st_mtime_ns)
                     for p in _PACKAGE.rglob("*.py"))
    key = json.dumps([str(scenario.resolve()), st.st_size, st.st_mtime_ns, method, conservative, sys.executable,
                      metadata.version("numba"), sources])
    return cache_dir() / "warm-up" / hashlib.sha256(key.encode()).hexdigest()[:32]


class WarmUpHelper:
    """A running helper process: the warm-up steps it reported done, waiting for one of them or
    for its end, stopping it, and marking the scenario warmed up."""

    def __init__(self, proc: subprocess.Popen, marker: Path) -> None:
        self._proc = proc
        self._marker = marker
        self._done: set[str] = set()
        self._ended = False
        self._killed = False
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self._proc.stdout:
            word, _, step = line.strip().partition(" ")
            if word == "done":
                with self._changed:
                    self._done.add(step)
                    self._changed.notify_all()
        with self._changed:
            self._ended = True
            self._changed.notify_all()

    @property
    def done(self) -> frozenset[str]:
        """The steps the helper has finished (their kernels are in the cache)."""
        with self._changed:
            return frozenset(self._done)

    def wait_for(self, step: str, timeout: float = _WAIT_S) -> bool:
        """Block until the helper reports `step` done (True) or ends without it (False)."""
        with self._changed:
            self._changed.wait_for(lambda: step in self._done or self._ended, timeout)
            return step in self._done

    def finish(self, *, wait: bool, timeout: float = _WAIT_S) -> int | None:
        """Wait for the helper to end (wait=True); else stop it now, unless it has done all its
        steps ("done all": it is only exiting, so it is left to end by itself). Its exit code
        (None while it runs or after being stopped)."""
        if wait:
            try:
                self._proc.wait(timeout)
            except subprocess.TimeoutExpired:
                pass
        exiting = not wait and ALL in self.done
        if self._proc.poll() is None and not exiting:
            self._proc.kill()
            self._proc.wait()
            self._killed = True
        return self.exit_code

    @property
    def exit_code(self) -> int | None:
        """0 once it ended after all its steps; None while it runs or if it was stopped."""
        code = self._proc.poll()
        return None if self._killed else code

    def mark_warm(self) -> None:
        """Record that this scenario's kernels are now in the cache: no helper next time."""
        try:
            self._marker.parent.mkdir(parents=True, exist_ok=True)
            self._marker.write_text(time.strftime("%Y-%m-%dT%H:%M:%S\n"), encoding="utf-8")
        except OSError:
            pass  # a read-only cache: a helper again next time, which costs only its CPU


def start_helper(scenario: str | os.PathLike, *, method: str = "surface",
                 conservative: bool | None = None) -> WarmUpHelper | None:
    """Start a helper for planning the scenario file with `method` (`conservative`: the
    --continuum override, None for the scenario's own), or None (see the module docstring)."""
    path = Path(scenario)
    switch = os.environ.get(ENV_SWITCH, "")
    if (switch == "0" or os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")
            or (switch != "1" and not _idle_cpu()) or not path.is_file()):
        return None
    try:
        marker = _marker(path, method, conservative)
    except (OSError, metadata.PackageNotFoundError):
        return None
    if marker.exists() or _ahead_of_time():
        return None
    # The child runs `ft_ompl.methods.warmup` (named, not imported: that module imports this one).
    argv = [sys.executable, "-m", "ft_ompl.methods.warmup", str(path)]
    if conservative is not None:
        argv.append("--continuum" if conservative else "--no-continuum")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir()))  # the cache this process uses
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True, env=env)
    return WarmUpHelper(proc, marker)
