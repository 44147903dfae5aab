"""The plan-file entry of a plain (unprotected) path: no certificate keys, only the common ones."""

from __future__ import annotations



from ft_ompl.plans.reader import (CommonPart, PlanMethod, ReadOut, Reader)
from ft_ompl.plans.result import PlanResult


__all__ = ['CODEC']


def _write_plain(result: PlanResult, full: bool) -> dict:
    return {"window": None, "surface": None}


def _read_plain(data: dict, r: Reader, c: CommonPart) -> ReadOut:
    return None, {} if c.path is None else {"nominal_path": c.path}, []


CODEC = PlanMethod(statuses=("unprotected", "no_path", "unreachable", "budget_exhausted"), needs_path=("unprotected",),
                   keys=(), write=_write_plain, read=_read_plain)
