"""Shared helpers: import scripts as modules, run them as (MPI) subprocesses."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from rftc_fem.script_runs import child_env

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "scripts"
MPIRUN_VARS = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
               "OMPI_MCA_rmaps_base_oversubscribe": "1"}
"""What ``mpirun`` needs in a child's environment here: run as root, more ranks than cores."""


def load_script(name: str):
    """Import scripts/<name>.py as a module (scripts are documentation and library); ``name``
    relative to scripts/, e.g. ``checks/verification``."""
    spec = importlib.util.spec_from_file_location(f"scripts_{name.replace('/', '_')}",
                                                  SCRIPTS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up while it executes
    spec.loader.exec_module(mod)
    return mod


def run_script(name: str, *args: str, ranks: int = 1, timeout: float = 900.0,
               check: bool = True) -> subprocess.CompletedProcess:
    """Run scripts/<name>.py under ``python -m mpi4py`` (so one failing rank aborts all);
    ``name`` as in ``load_script``."""
    env = child_env(**MPIRUN_VARS)
    cmd = [sys.executable, "-m", "mpi4py", str(SCRIPTS / f"{name}.py"), *args]
    if ranks > 1:
        cmd = ["mpirun", "-n", str(ranks), *cmd]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=timeout)
    if check and proc.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="session")
def verification():
    """The verification script as a module."""
    return load_script("checks/verification")
