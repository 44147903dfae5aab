"""Where the compiled (numba) kernels are cached: a per-user folder, never the install folder.

numba's default for `@njit(cache=True)` is a `__pycache__` folder beside the source, i.e. inside
the installed package. That breaks read-only installs (a system site-packages, a container
image) and leaves files pip does not know about, so uninstalling leaves an empty `ft_ompl/`
folder in site-packages that Python then imports as a namespace package, shadowing a later
editable install. We point numba at a per-user cache folder instead:

1. `NUMBA_CACHE_DIR`, when the user set it, is honoured as it is;
2. else `FT_OMPL_CACHE_DIR` (a folder of ft_ompl's own; the kernels go into its `numba/`);
3. else the platform's user cache folder: `$XDG_CACHE_HOME/ft_ompl` or `~/.cache/ft_ompl`
   (Linux), `~/Library/Caches/ft_ompl` (macOS), `%LOCALAPPDATA%/ft_ompl/Cache` (Windows);
4. if that cannot be written, a folder of this user's in the temporary directory.

numba's cache index keys every entry by the source file's full path and time stamp, so several
installs (or versions) share the folder safely, and an upgrade recompiles what changed.

`configure()` runs when `ft_ompl` is imported, before any kernel module is, and costs a few
file-system calls: it imports nothing heavy.

`CompileClock` measures what numba spends compiling (not loading from this cache) while it is
active, per kernel: `plan` uses it to report the compile time that was left inside the planning
(none once the warm-up, `ft_ompl.methods.warmup`, covered the method), and `ft-ompl bench
coldstart` to name what a first run compiles.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["cache_dir", "configure", "CompileClock"]


def _user_cache_root() -> Path:
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
        return Path(base) / "ft_ompl" / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "ft_ompl"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ft_ompl"


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(path, os.W_OK | os.X_OK)


def cache_dir() -> Path:
    """The folder numba caches ft_ompl's kernels in (see the module docstring for the order)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    own = os.environ.get("FT_OMPL_CACHE_DIR")
    try:
        root = Path(own) if own else _user_cache_root()
    except RuntimeError:  # no home directory to expand
        root = None
    if root is not None and _writable(root / "numba"):
        return root / "numba"
    uid = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    return Path(tempfile.gettempdir()) / f"ft_ompl-{uid}" / "numba"


def configure() -> Path:
    """Point numba's kernel cache at `cache_dir()` (also when numba was imported before us)."""
    path = cache_dir()
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    numba = sys.modules.get("numba")
    if numba is not None:  # numba read its configuration at import: set it there too
        numba.config.CACHE_DIR = str(path)
    return path


class CompileClock:
    """A context manager: the wall-clock seconds numba spends compiling kernels while it is
    active (`seconds`, outermost compilations only: a kernel compiled inside another one's
    compilation is counted once, in its caller) and, per kernel, how many specialisations
    (signatures) were compiled and their seconds (`kernels`: "module.name" -> [count, seconds],
    inner kernels included). Loading a kernel from the cache is not compiling and is not counted."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.kernels: dict[str, list] = {}
        self._starts: list[float] = []
        self._listener = None

    def __enter__(self) -> "CompileClock":
        from numba.core import event

        clock = self

        class _Listener(event.Listener):
            def on_start(self, ev: event.Event) -> None:
                clock._starts.append(time.perf_counter())

            def on_end(self, ev: event.Event) -> None:
                dt = time.perf_counter() - clock._starts.pop()
                func = getattr(ev.data.get("dispatcher"), "py_func", None)
                name = f"{func.__module__}.{func.__qualname__}" if func is not None else "?"
                entry = clock.kernels.setdefault(name, [0, 0.0])
                entry[0] += 1
                entry[1] += dt
                if not clock._starts:
                    clock.seconds += dt

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc: object) -> None:
        from numba.core import event

        event.unregister("numba:compile", self._listener)
