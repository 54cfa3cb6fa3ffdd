"""Checkpoint and restart: the whole time-stepping state of a Simulation on disk.

A checkpoint holds everything the next step depends on, so that a run restarted from it
reproduces the uninterrupted run bit for bit:

- the unknown Functions of every system the simulation solves (plate positions r,
  temperatures T) and the global unknowns of its terms (rigid-body coordinates, Lagrange
  multipliers), through ``GlobalTerm.values()``;
- every integrator's history (``state()``): generalized-alpha q_n, qd_n, qdd_n, a_n
  (Eqs. 56-58), the theta method's p_n with the configuration and loads at t_n (Eq. 68),
  the contact history (contact points, tangential tractions, Sec. 3);
- the objects in ``Simulation.state_holders`` (the ``ShadowCaster``'s c_s of Eq. 36);
- the loop state (time, next step size, growth counter) and the run counters;
- whatever the caller adds (``run_scene``: the probe rows so far and output counters).

Every object with state implements :class:`Stateful`. Layout on disk::

    DIR/latest                 name of the newest complete checkpoint (replaced atomically)
    DIR/step_00000120/header.json, rank0.npz, rank1.npz, ...

Each rank writes its own part of the distributed arrays (ghosts included), so a restart
needs the same number of ranks; the header also records the time, the step, the code
version and the run's arguments, which a restart must repeat (its PETSc options may differ:
another Newton strategy or tolerance continues the same model, with a warning). A
checkpoint is written into a temporary directory that is renamed into place and only then
named in ``latest``: a run killed while writing leaves the previous checkpoint loadable.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Protocol, Sequence, runtime_checkable

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from .assembly import MonolithicSystem
from .simulation import Simulation

FORMAT = 1
LATEST = "latest"
HEADER = "header.json"

OUTPUT_ONLY = ("out", "overwrite", "t_end", "checkpoint_every", "restart", "no_progress",
               "log_level", "traceback", "pictures", "write_every")
"""Command-line values a restart may change: where and how much is written, how far to go."""


class CheckpointError(ValueError):
    """A checkpoint that cannot be used for this run (the message is one line)."""


@runtime_checkable
class Stateful(Protocol):
    """An object whose arrays a checkpoint saves and restores."""

    def state(self) -> dict[str, np.ndarray]: ...
    def set_state(self, state: dict[str, np.ndarray]) -> None: ...


class SystemState:
    """The unknowns of a MonolithicSystem: field Functions (local arrays with ghosts) and
    the global unknowns of its terms (replicated on every rank)."""

    def __init__(self, system: MonolithicSystem) -> None:
        self.system = system

    def state(self) -> dict[str, np.ndarray]:
        out = {f"u{k}": u.x.array for k, u in enumerate(self.system.unknowns)}
        for k, term in enumerate(self.system.terms):
            if term.size:
                out[f"term{k}"] = term.values()
        return out

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        for k, u in enumerate(self.system.unknowns):
            u.x.array[:] = state[f"u{k}"]
        for k, term in enumerate(self.system.terms):
            if term.size:
                term.set_values(np.array(state[f"term{k}"]))


def holders(sim: Simulation) -> dict[str, Stateful]:
    """Every stateful part of ``sim`` by a stable name: the loop, the systems' unknowns, the
    integrators, stateful global terms, the hooks' state holders."""
    out: dict[str, Stateful] = {"simulation": sim}
    systems = []
    for newton in sim.stages:
        if all(newton.system is not s for s in systems):
            systems.append(newton.system)
    seen = []
    for k, system in enumerate(systems):
        out[f"system{k}"] = SystemState(system)
    for k, it in enumerate(sim.integrators):
        if not isinstance(it, Stateful):
            raise TypeError(f"integrator {type(it).__name__} has no state()/set_state(): it "
                            "cannot be checkpointed")
        out[f"integrator{k}"] = it
        seen.append(it)
    for j, system in enumerate(systems):
        for k, term in enumerate(system.terms):
            if isinstance(term, Stateful) and all(term is not s for s in seen):
                out[f"system{j}.term{k}"] = term
    for k, h in enumerate(sim.state_holders):
        out[f"holder{k}"] = h
    return out


def _gather(parts: dict[str, Stateful]) -> dict[str, np.ndarray]:
    return {f"{name}:{key}": np.array(arr) for name, obj in parts.items()
            for key, arr in obj.state().items()}


def _split(arrays: dict[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
    out: dict[str, dict[str, np.ndarray]] = {}
    for full, arr in arrays.items():
        name, key = full.split(":", 1)
        out.setdefault(name, {})[key] = arr
    return out


def code_version() -> dict:
    """Package version and, in a git checkout, the commit (recorded in the header)."""
    try:
        version = metadata.version("rftc-fem")
    except metadata.PackageNotFoundError:
        version = None
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                                capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return {"package": version, "commit": commit or None}


def _json(value):
    """Arguments as JSON values (for the header and for comparing them)."""
    return json.loads(json.dumps(value, default=lambda v: v.item() if isinstance(v, np.generic)
                                 else v.tolist() if isinstance(v, np.ndarray) else str(v)))


@dataclass(frozen=True)
class Schedule:
    """When to write: every ``steps`` accepted steps or every ``seconds`` of wall time."""

    steps: int | None = None
    seconds: float | None = None

    @classmethod
    def parse(cls, text: str) -> "Schedule":
        """``"200"``: every 200 steps; ``"300s"``: every 300 s of wall time."""
        s = str(text).strip()
        try:
            if s.endswith("s"):
                value = float(s[:-1])
                if np.isfinite(value) and value > 0:
                    return cls(seconds=value)
            else:
                value = int(s)
                if value > 0:
                    return cls(steps=value)
        except ValueError:
            pass
        raise argparse.ArgumentTypeError(
            f"expected a positive number of steps (200) or of wall seconds (300s), got {text!r}")


@dataclass
class Options:
    """Checkpointing of one run: schedule, directory to restart from, the run's arguments."""

    every: Schedule | None = None
    restart: Path | None = None
    arguments: dict = field(default_factory=dict)

    @classmethod
    def from_args(cls, args: argparse.Namespace | None, **run) -> "Options":
        """From a script's parsed command line; ``run``: values of the run itself (dt, tol
        ...) that identify it with the arguments (those of ``OUTPUT_ONLY`` may change)."""
        if args is None:
            return cls(arguments=_json(run))
        every = getattr(args, "checkpoint_every", None)
        restart = getattr(args, "restart", None)
        arguments = {k: v for k, v in vars(args).items() if k not in OUTPUT_ONLY}
        return cls(every=every, restart=None if restart is None else Path(restart),
                   arguments=_json({**arguments, **run, "petsc": _solver_options()}))


def _solver_options() -> dict:
    """PETSc options that can change the numbers (monitors and viewers cannot)."""
    return {k: v for k, v in PETSc.Options().getAll().items()
            if not any(w in k for w in ("monitor", "view", "log"))}


class Writer:
    """Writes checkpoints of a simulation into ``directory`` on ``schedule`` (collective)."""

    def __init__(self, directory: Path, schedule: Schedule, header: dict,
                 comm: MPI.Comm = MPI.COMM_WORLD) -> None:
        self.directory = Path(directory)
        self.schedule = schedule
        self.header = header
        self.comm = comm
        self._last = time.perf_counter()
        self.written = 0

    def due(self, steps: int) -> bool:
        """Is a checkpoint due after ``steps`` accepted steps? (the same answer on all ranks)"""
        if self.schedule.steps is not None:
            return steps % self.schedule.steps == 0
        late = time.perf_counter() - self._last >= self.schedule.seconds
        return bool(self.comm.bcast(late, root=0))

    def write(self, parts: dict[str, Stateful], t: float, step: int, extra: dict) -> Path:
        """Save ``parts`` at time t after ``step`` accepted steps; ``extra``: header fields."""
        comm = self.comm
        name = f"step_{step:08d}"
        final = self.directory / name
        tmp = self.directory / f".{name}.tmp"
        if comm.rank == 0:
            self.directory.mkdir(parents=True, exist_ok=True)
            if tmp.exists():
                shutil.rmtree(tmp)
            tmp.mkdir()
        comm.barrier()
        with open(tmp / f"rank{comm.rank}.npz", "wb") as fh:
            np.savez(fh, **_gather(parts))
            fh.flush()
            os.fsync(fh.fileno())
        comm.barrier()
        if comm.rank == 0:
            header = {"format": FORMAT, "t": t, "step": step, "ranks": comm.size,
                      "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                      **self.header, **extra}
            _write_atomic(tmp / HEADER, json.dumps(header, indent=2) + "\n")
            if final.exists():
                shutil.rmtree(final)
            os.replace(tmp, final)
            _write_atomic(self.directory / LATEST, name + "\n")
            for old in [*self.directory.glob("step_*"), *self.directory.glob(".step_*.tmp")]:
                if old.name != name:  # older ones, and leftovers of a run killed in a write
                    shutil.rmtree(old)
        comm.barrier()
        self._last = time.perf_counter()
        self.written += 1
        return final


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


@dataclass
class Checkpoint:
    """A loaded checkpoint: its directory, header and this rank's arrays."""

    path: Path
    header: dict
    arrays: dict[str, dict[str, np.ndarray]]


def resolve(directory: Path) -> Path:
    """The checkpoint a path names: a checkpoint directory itself, or the newest one of a
    directory of checkpoints (its ``latest``)."""
    d = Path(directory)
    if (d / HEADER).is_file():
        return d
    latest = d / LATEST
    if latest.is_file():
        target = d / latest.read_text().strip()
        if (target / HEADER).is_file():
            return target
    raise CheckpointError(f"--restart {directory}: no checkpoint there (no {HEADER} or "
                          f"{LATEST})")


def load(directory: Path, comm: MPI.Comm = MPI.COMM_WORLD) -> Checkpoint:
    """Read the header and this rank's arrays; refuses a different number of ranks."""
    path = resolve(directory)
    header = json.loads((path / HEADER).read_text())
    if header.get("format") != FORMAT:
        raise CheckpointError(f"--restart {directory}: checkpoint format "
                              f"{header.get('format')!r}, this code reads {FORMAT}")
    if header["ranks"] != comm.size:
        raise CheckpointError(f"--restart {directory}: written by {header['ranks']} MPI "
                              f"rank(s), this run has {comm.size}; restart with "
                              f"mpirun -n {header['ranks']}")
    with np.load(path / f"rank{comm.rank}.npz") as data:
        arrays = _split({k: data[k] for k in data.files})
    return Checkpoint(path, header, arrays)


def check_arguments(ck: Checkpoint, arguments: dict) -> list[str]:
    """Refuse a restart whose arguments differ from the checkpointed run's (one line); the
    PETSc options (solver settings: Newton strategy, tolerances, factorization) may differ,
    which the returned list names (the restart then continues the same model with another
    solver, equal to the uninterrupted run only within the solver's tolerance)."""
    saved = dict(ck.header.get("arguments", {}))
    arguments = dict(arguments)
    old, new = saved.pop("petsc", {}), arguments.pop("petsc", {})
    solver = [f"-{k} {new.get(k, '(unset)')} (checkpoint: {old.get(k, '(unset)')})"
              for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
    diff = sorted(k for k in set(saved) | set(arguments) if saved.get(k) != arguments.get(k))
    if diff:
        shown = ", ".join(f"{k} = {arguments.get(k)!r} (checkpoint: {saved.get(k)!r})"
                          for k in diff[:3])
        more = f" and {len(diff) - 3} more" if len(diff) > 3 else ""
        raise CheckpointError(f"--restart {ck.path}: arguments differ from the checkpointed "
                              f"run: {shown}{more}")
    return solver


def restore(parts: dict[str, Stateful], ck: Checkpoint, caller: Sequence[str] = ()) -> None:
    """Set the state of ``parts`` from ``ck``; names, keys and shapes must match.
    ``caller``: names of checkpointed parts the caller restores itself."""
    missing = sorted(set(parts) - set(ck.arrays))
    extra = sorted(set(ck.arrays) - set(parts) - set(caller))
    if missing or extra:
        raise CheckpointError(f"--restart {ck.path}: checkpoint of a different scene "
                              f"(missing {missing or 'nothing'}, unknown {extra or 'nothing'})")
    for name, obj in parts.items():
        now, saved = obj.state(), ck.arrays[name]
        for key in sorted(set(now) | set(saved)):
            if key not in now or key not in saved or \
                    np.shape(now[key]) != np.shape(saved[key]):
                raise CheckpointError(
                    f"--restart {ck.path}: {name}:{key} has shape "
                    f"{np.shape(saved[key]) if key in saved else None} in the checkpoint, "
                    f"{np.shape(now[key]) if key in now else None} in this scene")
    for name, obj in parts.items():
        obj.set_state(ck.arrays[name])
