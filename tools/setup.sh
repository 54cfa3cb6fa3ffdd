#!/usr/bin/env bash
# One-shot, idempotent set-up on Debian 12/13: apt packages, a venv on Debian's python,
# and the project with its PyPI dependencies. Fast when already done (stamp file).
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
venv="${RFTC_VENV:-$top/.venv}"
stamp="$venv/.rftc-setup-stamp"
key=$(cat "$top/pyproject.toml" "$top/tools/setup.sh" | sha256sum | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$key" ] && "$venv/bin/python" -c "import dolfinx" 2>/dev/null; then
    exit 0
fi
# Debian packages: DOLFINx (with PETSc/MUMPS, petsc4py, mpi4py, UFL, FFCx, Basix), a C
# compiler for FFCx's JIT, and OpenBLAS (MUMPS' factorisations are 3-4x faster than with the
# reference BLAS, docs/benchmarks.md; the serial build keeps BLAS threads off the MPI cores),
# Mesa's EGL + software OpenGL for pyvista's off-screen pictures (VTK finds no display),
# and h5py built against Debian's HDF5 (the PyPI wheel's own libhdf5 clashes with DOLFINx's)
pkgs="python3-dolfinx python3-venv python3-pip python3-dev gcc libc6-dev make libopenblas0-serial
      libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri python3-h5py"
missing=$(for p in $pkgs; do dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q "ok installed" || echo "$p"; done)
if [ -n "$missing" ]; then
    SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
    echo "[setup] installing Debian packages:" $missing
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi
if [ ! -x "$venv/bin/python" ]; then
    echo "[setup] creating $venv (Debian python, system site packages)"
    /usr/bin/python3 -m venv --system-site-packages "$venv"
fi
echo "[setup] installing rftc-fem and its PyPI dependencies"
"$venv/bin/python" -m pip install -q --disable-pip-version-check -e "$top[dev]"
# the numpy in use must have the major version Debian built petsc4py/dolfinx against
"$venv/bin/python" - <<'PY'
import subprocess, numpy, dolfinx, petsc4py.PETSc
deb = subprocess.run(["/usr/bin/python3", "-I", "-c", "import numpy; print(numpy.__version__)"],
                     capture_output=True, text=True, check=True).stdout.strip()
assert numpy.__version__.split(".")[0] == deb.split(".")[0], (numpy.__version__, deb)
PY
echo "$key" > "$stamp"
