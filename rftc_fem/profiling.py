"""Where a run's time goes: rftc timers (``timed``) and PETSc log events.

``with timed(part):`` adds a block's wall time to ``part`` (about 1 us a block; DOLFINx's
``common.Timer`` costs about 30, some 20 times a step); ``start()`` turns PETSc's event
log on (cheap; ``run_scene`` calls it);
``breakdown()`` returns, per part, the wall time and the call count of this rank:

- ``newton``: all Newton solves (everything below happens inside it, except output),
- ``assemble_residual`` / ``assemble_jacobian``: DOLFINx assembly plus the global terms
  (rigid bodies, joints, contact) added into the same vector / matrix; ``jacobian_kernels``
  the DOLFINx part (FFCx kernels and insertion) of the latter,
- ``contact``: the contact term's share of both assemblies (search, projection, law),
- ``factorization`` (PETSc PCSetUp: LU symbolic + numeric) and ``back_solve`` (PCApply),
- ``shadow``: the ray casting for c_s after each step, ``output``: probes, XDMF, pictures.

A part a scene does not have is absent (count 0): no contact pairs, no contact work.
"""
from __future__ import annotations

from time import perf_counter

from petsc4py import PETSc

TIMERS = ("newton", "assemble_residual", "assemble_jacobian", "jacobian_kernels", "contact",
          "shadow", "output", "compile_forms")
EVENTS = {"factorization": "PCSetUp", "back_solve": "PCApply"}
_TOTALS: dict[str, list] = {}     # part -> [wall seconds, calls] in this process


class timed:
    """Context manager: the block's wall time and one call go to ``part`` (one of TIMERS)."""

    __slots__ = ("_q", "_t0")

    def __init__(self, part: str) -> None:
        if part not in TIMERS:
            raise ValueError(f"unknown timer part {part!r} (one of {', '.join(TIMERS)})")
        self._q = _TOTALS.setdefault(part, [0.0, 0])

    def __enter__(self) -> "timed":
        self._t0 = perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        q = self._q
        q[0] += perf_counter() - self._t0
        q[1] += 1


def start() -> None:
    """Begin PETSc's default event log (idempotent)."""
    PETSc.Log.begin()


def breakdown() -> dict:
    """{part: {"time_s": wall seconds, "count": calls}} of this rank, parts that ran."""
    out = {}
    for part in TIMERS:
        wall, count = _TOTALS.get(part, (0.0, 0))
        if count:
            out[part] = {"time_s": float(wall), "count": int(count)}
    for part, name in EVENTS.items():
        try:
            info = PETSc.Log.Event(name).getPerfInfo()
        except PETSc.Error:  # the event log was not started (start())
            continue
        if info.get("count", 0):
            out[part] = {"time_s": float(info["time"]), "count": int(info["count"])}
    return out


def since(before: dict, after: dict | None = None) -> dict:
    """The parts' time and calls between two ``breakdown()`` snapshots."""
    after = breakdown() if after is None else after
    out = {}
    for part, q in after.items():
        b = before.get(part, {"time_s": 0.0, "count": 0})
        if q["count"] > b["count"]:
            out[part] = {"time_s": q["time_s"] - b["time_s"], "count": q["count"] - b["count"]}
    return out


def step_cost(parts: dict, steps: int, wall_s: float) -> dict:
    """Cost of a step against its yardsticks (issues 6 and 14).

    - ``assembly_plus_lu_s``: one Jacobian assembly + one factorization of the same system,
      ``ratio`` = step / that;
    - ``floor_s``: the step's floor, (one assembly through the FFCx kernels + one LU) times
      the Newton iterations per step (one back solve each: PCApply's count), and
      ``floor_ratio`` = step / floor. Modified Newton, which skips most assemblies and
      factorizations, can go below this floor.
    """
    def mean(p: str) -> float:
        q = parts.get(p)
        return q["time_s"] / q["count"] if q else 0.0

    unit = mean("assemble_jacobian") + mean("factorization")
    per_step = wall_s / steps if steps else float("nan")
    its = parts.get("back_solve", {}).get("count", 0) / steps if steps else 0.0
    floor = its * (mean("jacobian_kernels") + mean("factorization"))
    return {"step_s": per_step, "assembly_plus_lu_s": unit,
            "ratio": per_step / unit if unit > 0 else float("nan"),
            "newton_iterations_per_step": its,
            "jacobians_per_step": parts.get("factorization", {}).get("count", 0) / steps
            if steps else 0.0,
            "floor_s": floor, "floor_ratio": per_step / floor if floor > 0 else None}
