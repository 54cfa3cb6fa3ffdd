"""A scene script run as its own serial process, and its outputs read back.

What the benchmarks that compare runs need: each run in a fresh process, so that its
timings are its own (no forms compiled or memory warmed by an earlier run in the same
process), its summary.json and probes.csv read back as data."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .io import read_probes

ROOT = Path(__file__).resolve().parents[1]
SCENE_SCRIPTS = ROOT / "scripts"
"""The paper's examples (scripts/*.py)."""


@dataclass(frozen=True)
class ScriptRun:
    """A finished run: its summary.json and probe history ({"t" or probe name: values})."""

    summary: dict
    probes: dict[str, np.ndarray]


def child_env(paths: Sequence[str | Path] = (), **variables: str) -> dict:
    """The environment of a process started from Python: this repository first on
    PYTHONPATH (then ``paths``), no MPI job variables, so that a child of an ``mpirun`` rank
    starts as a singleton, and ``variables`` set (e.g. XDG_CACHE_HOME)."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("OMPI_COMM", "OMPI_MCA_orte", "PMIX_", "PMI_", "PRTE_"))
           or k.startswith("OMPI_ALLOW")}
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT), *map(str, paths), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.update(variables)
    return env


def run_script(script: str | Path, args: Sequence[str], out: Path) -> ScriptRun:
    """Run ``script`` (a name in scripts/ or a path) serially with ``args`` into ``out``
    (cleared first); a failed run raises RuntimeError with the end of its stderr."""
    path = Path(script) if Path(script).is_absolute() else SCENE_SCRIPTS / script
    cmd = [sys.executable, str(path), *map(str, args), "--out", str(out), "--no-progress",
           "--overwrite"]
    proc = subprocess.run(cmd, env=child_env(), capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed (exit {proc.returncode}):\n"
                           f"{proc.stderr[-2000:]}")
    out = Path(out)
    return ScriptRun(json.loads((out / "summary.json").read_text()),
                     read_probes(out / "probes.csv"))
