"""The kernels a plan calls from Python, compiled ahead of time when ft_ompl is installed.

Compiling the self-motion tracer and the collision kernels is most of a first run's time on a
spatial arm (seconds, against a fraction of a second to load them from numba's cache later).
`pip install` therefore compiles them once into an extension module, `ft_ompl.kernels._compiled`
(setup.py calls `extension()`; numba's `pycc` generates it from the same Python functions, so the
compiled code is the JIT's, and tests check that both give the same bits). At run time every
Python call site goes through an `Entry` of this module:

- `Entry(name)(*args)` calls the ahead-of-time function compiled for exactly these argument types
  (numba's own type of each argument, looked up once per distinct argument fingerprint);
- any other types, a kernel source file changed since the build (an editable install being
  edited), no extension at all (no C compiler at install, numba without `pycc`) or
  `FT_OMPL_AOT=0` fall back to the numba dispatcher, compiled on first use and cached as before
  (`ft_ompl.kernels.cache`).

Only the entry kernels are listed here, each with the argument types its call sites pass
(`SIGNATURES`); the kernels they call are compiled into the module with them. numba code keeps
calling the dispatchers themselves. The collision kernels are compiled for the obstacle kinds of
the bundled scenarios and of the study's scenes (`SCENES`); others compile on first use. See
docs/design.md §17 ("Compiled kernels, and what a first run costs").
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import os
from pathlib import Path
from typing import Any, Callable

__all__ = ["Entry", "SIGNATURES", "SCENES", "SOURCES", "source_digest", "compiled_module", "extension", "status"]

_KERNELS = Path(__file__).resolve().parent
# The files whose numba functions the module contains (and this one, its signatures): a change to
# any of them makes the built module stale.
SOURCES = ("ahead_of_time.py", "chain.py", "collision.py", "fk.py", "neighbours.py", "small_linalg.py", "../angles.py")
MODULE = "ft_ompl.kernels._compiled"
SWITCH = "FT_OMPL_AOT"  # "0": build without the module (setup.py), or run without it


def source_digest() -> int:
    """A 63-bit digest of `SOURCES` (the built module returns the one it was built from)."""
    h = hashlib.sha256()
    for name in SOURCES:
        h.update((_KERNELS / name).read_bytes())
    return int.from_bytes(h.digest()[:8], "little") >> 1


# --- the entry kernels and their argument types ------------------------------------------------

def _types():
    from numba.core import types as nt

    def arr(dtype, ndim, readonly=False):
        return nt.Array(dtype, ndim, "C", readonly=readonly)

    t = {"f8": nt.float64, "i8": nt.int64, "b1": nt.boolean, "none": nt.none}
    for ndim in (1, 2, 3):
        t[f"F{ndim}"], t[f"RF{ndim}"] = arr(nt.float64, ndim), arr(nt.float64, ndim, True)
        t[f"I{ndim}"], t[f"RI{ndim}"] = arr(nt.int64, ndim), arr(nt.int64, ndim, True)
        t[f"B{ndim}"], t[f"RB{ndim}"] = arr(nt.bool_, ndim), arr(nt.bool_, ndim, True)
    return t


# Argument types by parameter, in the notation of `_types` (R: read-only; the robot's arrays are).
# ChainArgs and the task point's kernel target (`ft_ompl.robot.kernel_data`, `TaskPoint.kernel_target`).
_CHAIN = "RF3 RF2 RF2 RF2 RF1 i8 f8 F1 F2"
_CHAIN_FRAMES = "RF3 RF2 RF2 RF2 RF1"  # rot, trans, axes, tip_rot, tip_trans


def _points(planar: bool, extra: bool) -> str:
    """PointArgs: links, rp, tp, axes, tip_p (None for planar arms), ex_frame, ex_p."""
    chain = "none none none none" if planar else "RF3 RF2 RF2 RF1"
    return f"RF1 {chain} " + ("RI1 RF2" if extra else "none none")


def _scene(pairs: bool, capsules: bool, boxes: bool) -> str:
    """SceneArgs: d, link_a, link_b, link_f, link_r, pair_i, pair_j, sc, sr, c0, c1, cr, bc, brot, bhalf, bradius."""
    return ("i8 RI1 RI1 RI1 RF1 " + ("RI1 RI1" if pairs else "none none") + " F2 F1 "
            + ("F2 F2 F1" if capsules else "none none none") + " " + ("F2 F3 F2 F1" if boxes else "none none none none"))


# The obstacle kinds the collision kernels are compiled for: (planar, extra capsules off the chain,
# self-collision pairs, capsule obstacles, boxes). Planar arms among disks; spatial arms, with and
# without a tool's capsules, among boxes (the table-top scenes) or in free space.
SCENES = (
    (True, False, False, False, False),
    (False, False, True, False, True),
    (False, True, True, False, True),
    (False, False, True, False, False),
    (False, True, True, False, False),
)

_OWN = {  # collision kernels: their own arguments, before the robot's points and the scene
    "states_clearance": "F2 b1",
    "states_link_clearance": "F2",
    "paths_free": "F3 I1",
    "monotone_paths_free": "F1 F2 I1 F1 F1 i8 I1 F1 F1",
}


def _signature_specs() -> dict[str, list[str]]:
    specs = {
        "chain.trace_run": [f"F1 F1 f8 i8 RB1 RF1 RF1 {_CHAIN} F2"],
        "chain.initial_tangent": [f"F1 {_CHAIN}"],
        "chain.limit_crossing": [f"F1 F1 RF1 RF1 {_CHAIN}"],
        "chain.near_polyline": ["F2 RF2 B1 f8", "F2 F2 B1 f8"],
        "fk.chain_frames_batch": [f"F2 {_CHAIN_FRAMES}"],
        "fk.robot_points_batch": ["F2 RF3 RF2 RF2 RF1 RI1 RF2"],
        "neighbours.greedy_keep": ["I1 I1 i8"],
        "neighbours.close_pairs": ["F2 B1 f8"],
        "neighbours.sample_grid": ["F2 B1 f8"],
        "neighbours.near_grid": ["F2 I1 I1 F1 F1 I1 I1 I1 I1 F2 B1 f8"],
        "small_linalg.null_spaces": ["F3 i8"],
    }
    for kernel, own in _OWN.items():
        specs[f"collision.{kernel}"] = [f"{own} {_points(planar, extra)} {_scene(pairs, caps, boxes)}"
                                        for planar, extra, pairs, caps, boxes in SCENES]
    return specs


SIGNATURES = _signature_specs()


@functools.cache
def _signatures() -> dict[str, list[tuple]]:
    """`SIGNATURES` as numba types (built once: every Entry and the build read them)."""
    t = _types()
    return {name: [tuple(t[w] for w in spec.split()) for spec in specs] for name, specs in SIGNATURES.items()}


def _export_name(kernel: str, index: int) -> str:
    return f"{kernel.replace('.', '__')}__{index}"


def _dispatcher(kernel: str):
    module, _, name = kernel.partition(".")
    return getattr(importlib.import_module(f"ft_ompl.kernels.{module}"), name)


# --- the extension module (setup.py) ---------------------------------------------------------------

def _cc():
    """numba.pycc's description of `MODULE`: every entry kernel at each of its signatures, and
    `built_from()`, the `source_digest()` of the code it is compiled from."""
    import warnings

    with warnings.catch_warnings():  # pycc is marked "pending deprecation"; it is what numba has
        warnings.simplefilter("ignore")
        from numba.pycc import CC

    cc = CC(MODULE.rpartition(".")[2])
    cc.verbose = False
    for kernel, sigs in _signatures().items():
        py_func = _dispatcher(kernel).py_func
        for i, sig in enumerate(sigs):
            cc.export(_export_name(kernel, i), sig)(py_func)
    namespace: dict[str, Any] = {}
    exec(f"def built_from():\n    return {source_digest()}\n", namespace)
    cc.export("built_from", "i8()")(namespace["built_from"])
    return cc


def extension():
    """The setuptools Extension of `MODULE` (setup.py); setuptools compiles it when it builds."""
    ext = _cc().distutils_extension()
    ext.name = MODULE
    return ext


# --- run time --------------------------------------------------------------------------------------

_module: Any = None
_why_not = ""


def compiled_module():
    """The built module when it matches this code, else None (`status()` says why)."""
    global _module, _why_not
    if _module is None:
        if os.environ.get(SWITCH, "1") == "0":
            _module, _why_not = False, f"switched off ({SWITCH}=0)"
            return None
        try:
            mod = importlib.import_module(MODULE)
        except ImportError as exc:
            mod, _why_not = False, f"not built ({exc})"
        else:
            if mod.built_from() != source_digest():
                mod, _why_not = False, "built from other kernel sources (edited since the install): not used"
        _module = mod
    return _module or None


def status() -> str:
    """One line: whether the entry kernels run ahead-of-time code."""
    return f"ahead-of-time kernels: {'in use' if compiled_module() else _why_not}"


class Entry:
    """A kernel as Python calls it: the ahead-of-time function for these argument types, else
    the numba dispatcher (see the module docstring)."""

    def __init__(self, kernel: str) -> None:
        self.kernel = kernel
        self.jit = _dispatcher(kernel)
        self.__doc__ = self.jit.__doc__
        self._by_fingerprint: dict[tuple, Callable] = {}
        self._compiled: dict[tuple, Callable] | None = None
        try:  # numba's own (C) argument fingerprint, what its dispatcher looks compiled code up by
            from numba._dispatcher import compute_fingerprint
        except ImportError:  # a numba without it: every call goes to the dispatcher
            compute_fingerprint = None
        self._fingerprint = compute_fingerprint

    def _resolve(self, args: tuple) -> Callable:
        import numba

        if self._compiled is None:
            mod = compiled_module()
            self._compiled = {} if mod is None else {
                sig: getattr(mod, _export_name(self.kernel, i)) for i, sig in enumerate(_signatures()[self.kernel])}
        if not self._compiled:
            return self.jit
        try:
            types = tuple(numba.typeof(a) for a in args)
        except ValueError:  # an argument numba has no type for: the dispatcher says what is wrong
            return self.jit
        return self._compiled.get(types, self.jit)

    def resolves_compiled(self, *args) -> bool:
        """Whether a call with these arguments runs ahead-of-time code (nothing to compile)."""
        return self._resolve(args) is not self.jit

    def __call__(self, *args):
        if self._fingerprint is None:
            return self.jit(*args)
        try:
            key = tuple(map(self._fingerprint, args))
        except (ValueError, TypeError, NotImplementedError):  # a type numba cannot fingerprint
            return self.jit(*args)
        fn = self._by_fingerprint.get(key)
        if fn is None:
            fn = self._by_fingerprint[key] = self._resolve(args)
        return fn(*args)
