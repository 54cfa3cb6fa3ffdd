"""Command-line handling shared by every script: declared and checked flags, exit status.

A script declares its flags on :func:`parser` with the value checks of this module as
``type=`` (:data:`finite`, :data:`positive`, :data:`unit_interval` ...), parses them with
:func:`parse` and runs its body through :func:`main`, which turns the outcome into the exit
status (README, "What a run tells you"):

    0 the run reached t_end (and, with ``--check``, met its tolerance)
    1 ``--check``: the result is outside its tolerance
    2 usage error: an unknown or malformed argument, a value out of range, an --out that is
      not ours to write, a PETSc option no solver used
    3 the solve failed (Newton did not converge after all retries, NaN/inf)
    4 any other error (a bug or the environment: the message names it)
    130 / 143 interrupted by SIGINT / SIGTERM

Arguments that are not our flags go to PETSc only when they are solver options
(``-rftc_...``) or one of :data:`PETSC_GLOBAL`; anything else is refused.
"""
from __future__ import annotations

import argparse
import ctypes
import functools
import logging
import math
import shlex
import shutil
import signal
import sys
import traceback
from pathlib import Path
from typing import Callable, NoReturn, Sequence

from mpi4py import MPI
from petsc4py import PETSc

from . import simulation
from .checkpoint import CheckpointError, Schedule
from .integrators import check_predictor
from .newton import check_reuse

EXIT_OK, EXIT_CHECK, EXIT_USAGE, EXIT_SOLVE, EXIT_ERROR = 0, 1, 2, 3, 4

PETSC_PREFIX = "rftc_"
# global PETSc options a user may give besides the solvers' own (checked by PETSc itself)
PETSC_GLOBAL = ("log_view", "log_view_memory", "options_left", "options_view", "info")

# files a run writes first: a directory holding one of them is a run directory
RUN_MARKERS = ("summary.json", "probes.csv")


class UsageError(Exception):
    """Input the run cannot honour; its message is the one line printed (exit 2)."""


class CheckFailed(Exception):
    """A result outside its tolerance (exit 1); the message gives both numbers."""


# ## Value checks for ``type=``: each names what it accepts, argparse adds the option
class Number:
    """``type=`` for a finite number in an optional (open or closed) interval."""

    def __init__(self, kind: type = float, low: float | None = None, high: float | None = None,
                 low_open: bool = False, high_open: bool = False) -> None:
        self.kind, self.low, self.high = kind, low, high
        self.low_open, self.high_open = low_open, high_open
        what = "an integer" if kind is int else "a finite number"
        if low is not None and high is not None:
            self.__name__ = (f"{what} in {'(' if low_open else '['}{low:g}, {high:g}"
                             f"{')' if high_open else ']'}")
        elif low is not None:
            self.__name__ = f"{what} {'>' if low_open else '>='} {low:g}"
        elif high is not None:
            self.__name__ = f"{what} {'<' if high_open else '<='} {high:g}"
        else:
            self.__name__ = what

    def __call__(self, text: str) -> float | int:
        try:
            value = self.kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {self.__name__}, got {text!r}") from None
        ok = math.isfinite(value)
        if ok and self.low is not None:
            ok = value > self.low if self.low_open else value >= self.low
        if ok and self.high is not None:
            ok = value < self.high if self.high_open else value <= self.high
        if not ok:
            raise argparse.ArgumentTypeError(f"must be {self.__name__}, got {text!r}")
        return value


finite = Number()
positive = Number(low=0.0, low_open=True)
nonnegative = Number(low=0.0)
unit_interval = Number(low=0.0, high=1.0)
poisson_ratio = Number(low=-1.0, high=0.5, low_open=True, high_open=True)
count = Number(int, low=1)


def mesh_size(text: str) -> tuple[int, int]:
    """``type=`` for a mesh NXxNY (cells along x and y), e.g. 16x2."""
    try:
        nx, ny = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NXxNY like 16x2, got {text!r}") from None
    if nx < 1 or ny < 1:
        raise argparse.ArgumentTypeError(f"a mesh needs at least 1 x 1 cells, got {text!r}")
    return nx, ny


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (:class:`UsageError`), not usage + exit."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def parser(description: str, script: str, t_end: float | None = None,
           dt: float | None = None, run_directory: bool = True) -> Parser:
    """A Parser with the common flags (defaults shown in --help).

    ``run_directory``: the script's --out is a run directory it owns (refused when not
    empty unless --overwrite); benchmarks that only replace their own files say False.
    """
    p = Parser(description=description, allow_abbrev=False,
               formatter_class=argparse.ArgumentDefaultsHelpFormatter,
               epilog=f"PETSc options: -{PETSC_PREFIX}... (the solvers' prefix, e.g. "
                      f"-{PETSC_PREFIX}snes_monitor -{PETSC_PREFIX}ksp_type gmres) and "
                      + " ".join(f"-{o}" for o in PETSC_GLOBAL) + "; any other argument is "
                      "an error, and so is a PETSc option no solver used.")
    p.add_argument("--out", type=Path, default=Path("results") / script,
                   help="output directory" + (" (must be empty or new)" if run_directory
                                              else ""))
    if run_directory:
        p.add_argument("--overwrite", action="store_true",
                       help="clear --out first if it holds an earlier run")
    p.set_defaults(_run_directory=run_directory)
    if t_end is not None:
        p.add_argument("--t-end", type=positive, default=t_end, help="end time (s)")
    if dt is not None:
        p.add_argument("--dt", type=positive, default=dt, help="time step (s)")
        p.add_argument("--tol", type=positive, default=None,
                       help="adaptive step: local error tolerance (m) of the positions (an "
                            "angle or a temperature by the displacement it makes); --dt is "
                            "then the largest step (default: fixed step)")
        p.add_argument("--tol-temperature", type=positive, default=None, metavar="K",
                       help="adaptive step: local error tolerance of the temperatures (K; T1 "
                            "as the face-to-mid-plane difference), needs --tol (default: by "
                            "their thermal strain against --tol)")
        p.add_argument("--checkpoint-every", type=Schedule.parse, default=None,
                       metavar="N|Ns", help="write a checkpoint into OUT/checkpoint every N "
                       "steps (200) or N seconds of wall time (300s)")
        p.add_argument("--restart", type=Path, default=None, metavar="DIR",
                       help="continue from the checkpoint in DIR (e.g. OUT/checkpoint of the "
                            "stopped run; same MPI ranks and arguments, --t-end may change)")
    p.add_argument("--quick", action="store_true", help="CI-sized run (coarse, short)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--log-level", default="WARNING",
                   choices=("DEBUG", "INFO", "WARNING", "ERROR"), type=str.upper,
                   help="Python logging level")
    p.add_argument("--traceback", action="store_true",
                   help="print the full traceback of an error, not only its message")
    return p


_given_petsc: list[str] = []  # PETSc option names from the command line (no leading '-')
_state = {"traceback": False, "signal": None}


def parse(p: argparse.ArgumentParser, argv: Sequence[str] | None = None,
          quick: dict | None = None,
          check: Callable[[argparse.Namespace], None] | None = None) -> argparse.Namespace:
    """Parse and check the flags, then claim --out; nothing is written before all passed.

    ``quick``: values used with --quick for every option not on the command line; ``check``:
    cross-checks of the script (raise :class:`UsageError`) after the common ones (dt <=
    t_end). PETSc options (``-rftc_...`` and :data:`PETSC_GLOBAL`) go to PETSc's database.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    _state["traceback"] = "--traceback" in argv
    args, rest = p.parse_known_args(argv)
    petsc = _petsc_arguments(p, rest)
    _check_petsc_values(petsc)
    _state["traceback"] = args.traceback
    if quick:
        apply_quick(p, args, argv, **quick)
    dt, t_end = getattr(args, "dt", None), getattr(args, "t_end", None)
    if dt is not None and t_end is not None and dt > t_end:
        raise UsageError(f"argument --dt: {dt:g} s is longer than --t-end {t_end:g} s")
    if getattr(args, "tol_temperature", None) is not None and args.tol is None:
        raise UsageError("argument --tol-temperature: the adaptive step needs --tol (m) too")
    if check is not None:
        check(args)
    if getattr(args, "_run_directory", False):
        restart = getattr(args, "restart", None)
        if restart is not None and Path(args.out).resolve() in Path(restart).resolve().parents:
            if args.overwrite:   # continuing a run in its own directory
                raise UsageError(f"--overwrite would delete the checkpoint {restart} to "
                                 "restart from")
        else:
            claim_directory(Path(args.out), args.overwrite)
    if petsc:
        PETSc.Options().insertString(" ".join(shlex.quote(a) for a in petsc))
    # force: FFCx 0.5 configures the root logger when it is imported
    logging.basicConfig(level=getattr(logging, args.log_level, logging.WARNING),
                        format="%(levelname)s %(name)s: %(message)s", force=True)
    for sig in (signal.SIGINT, signal.SIGTERM):  # a stopped run still writes its summary
        signal.signal(sig, _interrupt)
    return args


def _petsc_arguments(p: argparse.ArgumentParser, rest: Sequence[str]) -> list[str]:
    """The PETSc options among the arguments argparse did not know; refuse the others."""
    out: list[str] = []
    expect_value = False
    for a in rest:
        if a.startswith("-") and not _is_number(a):
            name = a.lstrip("-")
            if a.startswith("--"):
                raise UsageError(f"unrecognized argument {a}")
            if not (name.startswith(PETSC_PREFIX) or name in PETSC_GLOBAL):
                flag = f"--{name.replace('_', '-')}"
                hint = f" (did you mean {flag}?)" if flag in p._option_string_actions else ""
                raise UsageError(f"unrecognized argument {a}{hint}: PETSc options must start "
                                 f"with -{PETSC_PREFIX} or be one of "
                                 + ", ".join(f"-{o}" for o in PETSC_GLOBAL))
            out.append(a)
            if name.startswith(PETSC_PREFIX):
                _given_petsc.append(name)
            expect_value = True
        elif expect_value:  # the value of the PETSc option before it
            out.append(a)
            expect_value = False
        else:
            raise UsageError(f"unrecognized argument {a!r}")
    return out


def _check_petsc_values(petsc: Sequence[str]) -> None:
    """Options of ours that PETSc does not check: ``-rftc_predictor`` (Newton's start) and
    ``-rftc_jacobian_reuse`` (Newton's strategy)."""
    checks = {PETSC_PREFIX + "predictor": check_predictor,
              PETSC_PREFIX + "jacobian_reuse": check_reuse}
    for k, a in enumerate(petsc):
        check = checks.get(a.lstrip("-"))
        if check is not None:
            try:
                check(petsc[k + 1] if k + 1 < len(petsc) else "")
            except ValueError as err:
                raise UsageError(f"argument {a}: {err}") from None


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def apply_quick(p: argparse.ArgumentParser, args: argparse.Namespace,
                argv: Sequence[str] | None = None, **values) -> None:
    """With --quick, use ``values`` for every option not given in ``argv`` (default: the
    command line): an explicit option wins, also one given at its default value."""
    if not args.quick:
        return
    argv = list(sys.argv[1:] if argv is None else argv)
    flags = {a.dest: a.option_strings for a in p._actions}
    for key, value in values.items():
        given = any(arg == f or arg.startswith(f + "=") for f in flags[key] for arg in argv)
        if not given:
            setattr(args, key, value)


# ## The run directory
def claim_directory(out: Path, overwrite: bool, comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """Make ``out`` ours: new or empty, or (``overwrite``) an earlier run's, then cleared.

    Only a directory holding one of :data:`RUN_MARKERS` is cleared, never one that holds
    the working directory; anything else is a :class:`UsageError` (decided on rank 0).
    """
    problem = None
    if comm.rank == 0:
        problem = _claim(Path(out), overwrite)
    problem = comm.bcast(problem, root=0)
    if problem:
        raise UsageError(f"--out {out}: {problem}")


def _claim(out: Path, overwrite: bool) -> str | None:
    if out.exists() and not out.is_dir():
        return "exists and is not a directory"
    if not out.exists() or not any(out.iterdir()):
        return None
    if not overwrite:
        return "is not empty (an earlier run?); pass --overwrite to replace it"
    if not any((out / m).is_file() for m in RUN_MARKERS):
        return ("is not empty and does not look like a run directory (no "
                + " or ".join(RUN_MARKERS) + "): refusing to clear it")
    real = out.resolve()
    if real == Path.cwd().resolve() or real in Path.cwd().resolve().parents:
        return "holds the working directory: refusing to clear it"
    for child in out.iterdir():
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child)
        else:
            child.unlink()
    return None


# ## PETSc options nobody used
def unused_petsc_options() -> list[str]:
    """The ``-rftc_...`` options of the command line that no solver has queried so far."""
    if not _given_petsc:
        return []
    used = ctypes.c_int(0)
    unused = []
    options_used = _petsc_options_used()
    for name in dict.fromkeys(_given_petsc):
        if options_used(None, name.encode(), ctypes.byref(used)) != 0:
            raise RuntimeError(f"PetscOptionsUsed failed for {name}")
        if not used.value:
            unused.append(f"-{name}")
    return unused


def check_petsc_options_used() -> None:
    """:class:`UsageError` naming the command line's PETSc options no solver used."""
    unused = unused_petsc_options()
    if unused:
        raise UsageError("PETSc option(s) not used by any solver (misspelt, or for a solver "
                         "this scene lacks): " + " ".join(unused))


@functools.cache
def _petsc_options_used():
    """PetscOptionsUsed(options, name, &flag) of the libpetsc petsc4py is linked to:
    petsc4py (3.18, 3.22) has no binding, so it is looked up through petsc4py's extension
    module, whose handle also finds the symbols of the libraries it links."""
    fn = ctypes.CDLL(PETSc.__file__).PetscOptionsUsed
    fn.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.POINTER(ctypes.c_int)]
    fn.restype = ctypes.c_int
    return fn


# ## Exit status
def _interrupt(signum, frame) -> None:
    _state["signal"] = signum
    name = signal.Signals(signum).name
    if simulation.STOP.solving:   # inside PETSc: the time loop raises after the solve
        simulation.STOP.signal = name
        return
    raise KeyboardInterrupt(name)


def status_code(summary: dict | None) -> int:
    """Exit status of a finished run from its summary's status (0 only for "completed")."""
    if not isinstance(summary, dict) or summary.get("status", "completed") == "completed":
        return EXIT_OK
    return EXIT_SOLVE


def main(body: Callable[[], dict | None], comm: MPI.Comm = MPI.COMM_WORLD) -> NoReturn:
    """Run a script's body and exit with the status of its outcome.

    ``body`` parses (:func:`parse`) and runs; it returns the summary (its "status" gives 0 or
    3) or None. A :class:`UsageError` and :class:`CheckFailed` are raised alike on every rank:
    rank 0 prints the one line. Any other exception may come from one rank only: that rank
    prints it and aborts every rank (MPI_Abort), so none waits forever in a collective call.
    """
    try:
        summary = body()
        check_petsc_options_used()
    except SystemExit:
        raise
    except (UsageError, CheckpointError) as err:
        _finish(comm, EXIT_USAGE, f"error: {err}", collective=True)
    except CheckFailed as err:
        _finish(comm, EXIT_CHECK, f"check failed: {err}", collective=True)
    except KeyboardInterrupt:
        signum = _state["signal"] or signal.SIGINT
        _finish(comm, 128 + signum, f"interrupted by {signal.Signals(signum).name}",
                collective=False)
    except Exception as err:
        _finish(comm, EXIT_ERROR, f"error: {type(err).__name__}: {err}", collective=False)
    code = status_code(summary)
    if code and comm.rank == 0:
        print(f"{Path(sys.argv[0]).name}: {summary['status']}", file=sys.stderr, flush=True)
    sys.exit(code)


def _finish(comm: MPI.Comm, code: int, message: str, collective: bool) -> NoReturn:
    """Print ``message`` (rank 0 when every rank has it, else the rank that has it) and exit;
    an error of one rank aborts them all."""
    name = Path(sys.argv[0]).name
    if _state["traceback"]:
        traceback.print_exc()
    if collective or comm.size == 1:
        if comm.rank == 0:
            print(f"{name}: {message.splitlines()[0] if message else ''}", file=sys.stderr,
                  flush=True)
        sys.exit(code)
    print(f"{name} (rank {comm.rank}): {message.splitlines()[0]}", file=sys.stderr, flush=True)
    comm.Abort(code)
    sys.exit(code)  # not reached
