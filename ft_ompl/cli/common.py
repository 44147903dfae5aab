"""What every command module shares: the input error, the one-line argparse, small converters."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import numpy as np

__all__ = ["InputError", "Parser", "add_scenario", "deg", "joint_triple", "json_default"]



class InputError(ValueError):
    """Bad command-line input that argparse cannot see (a value out of range, a bad file)."""


class Parser(argparse.ArgumentParser):
    """argparse, but usage errors are one line (and still exit 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message} (see --help)\n")
        raise SystemExit(2)


def deg(x: float) -> float | None:
    """Radians to degrees for JSON (None for an infinite limit)."""
    return None if not math.isfinite(x) else round(math.degrees(x), 9)


def add_scenario(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario TOML file (see scenarios/)")


def joint_triple(joints: list[int] | None, n: int) -> tuple[int, int, int]:
    if joints is None:
        return (0, 1, 2)
    if len(joints) != 3 or len(set(joints)) != 3 or not all(1 <= j <= n for j in joints):
        raise InputError(f"--joints needs three different joint numbers between 1 and {n}")
    return tuple(j - 1 for j in joints)  # type: ignore[return-value]


def json_default(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"cannot serialise {type(x).__name__}")
