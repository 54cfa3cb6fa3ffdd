"""Command-line handling shared by every script: common flags, the rest goes to PETSc."""
from __future__ import annotations

import argparse
import logging
import shlex
import signal
from pathlib import Path
from typing import Sequence

from petsc4py import PETSc

from .checkpoint import Schedule


def parser(description: str, script: str, t_end: float | None = None,
           dt: float | None = None) -> argparse.ArgumentParser:
    """An ArgumentParser with the flags of DESIGN.md section 5 (defaults shown in --help).

    Arguments it does not know (``-rftc_snes_monitor``, ``-rftc_ksp_type gmres`` ...) are
    handed to PETSc by :func:`parse`.
    """
    p = argparse.ArgumentParser(description=description,
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter,
                                epilog="Unknown arguments are PETSc options, e.g. "
                                       "-rftc_snes_monitor -rftc_ksp_type gmres.")
    p.add_argument("--out", type=Path, default=Path("results") / script,
                   help="output directory")
    if t_end is not None:
        p.add_argument("--t-end", type=float, default=t_end, help="end time (s)")
    if dt is not None:
        p.add_argument("--dt", type=float, default=dt, help="time step (s)")
        p.add_argument("--tol", type=float, default=None,
                       help="adaptive step: local error tolerance (m) of [55], --dt is then "
                            "the largest step (default: fixed step)")
        p.add_argument("--checkpoint-every", type=Schedule.parse, default=None,
                       metavar="N|Ns", help="write a checkpoint into OUT/checkpoint every N "
                       "steps (200) or N seconds of wall time (300s)")
        p.add_argument("--restart", type=Path, default=None, metavar="DIR",
                       help="continue from the checkpoint in DIR (e.g. OUT/checkpoint of the "
                            "stopped run; same MPI ranks and arguments, --t-end may change)")
    p.add_argument("--quick", action="store_true", help="CI-sized run (coarse, short)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--log-level", default="WARNING", help="Python logging level")
    return p


def parse(p: argparse.ArgumentParser, argv: Sequence[str] | None = None) -> argparse.Namespace:
    """Parse our flags; insert every unknown argument into the PETSc options database."""
    args, rest = p.parse_known_args(argv)
    bad = [a for a in rest if a.startswith("--")]
    if bad:
        p.error(f"unrecognized arguments: {' '.join(bad)} (PETSc options start with one '-')")
    if rest:
        PETSc.Options().insertString(" ".join(shlex.quote(a) for a in rest))
    logging.basicConfig(level=getattr(logging, str(args.log_level).upper(), logging.WARNING),
                        format="%(levelname)s %(name)s: %(message)s")
    signal.signal(signal.SIGTERM, _interrupt)  # a killed run still writes its summary
    return args


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def apply_quick(p: argparse.ArgumentParser, args: argparse.Namespace, **values) -> None:
    """With --quick, use ``values`` for every option still at its default (an explicit
    option on the command line wins)."""
    if not args.quick:
        return
    for key, value in values.items():
        if getattr(args, key) == p.get_default(key):
            setattr(args, key, value)
