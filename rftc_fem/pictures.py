"""Off-screen pictures of the deformed system (pyvista): plates coloured by a field, boxes.

Each rank sends its plate nodes (deformed position, scalar) to rank 0, which renders; the
function is collective.
"""
from __future__ import annotations

import logging
import os
import subprocess
import sys
from pathlib import Path
from typing import Sequence

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from . import compat

log = logging.getLogger(__name__)


class PlateSampler:
    """Deformed Q1 node positions of a plate and one scalar (UFL) on them."""

    def __init__(self, plate, scalar) -> None:
        msh = plate.mesh
        self.V = compat.function_space(msh, compat.lagrange_element(msh, 1, (3,)))
        self.S = compat.function_space(msh, compat.lagrange_element(msh, 1))
        pts = compat.interpolation_points(self.V)
        self._r = fem.Function(self.V)
        self._s = fem.Function(self.S)
        self._er = compat.expression(plate.r, pts)
        self._es = compat.expression(scalar, pts)
        self.msh = msh

    def gather(self):
        """(points (n, 3), scalar (n,), quads (m, 4)) on rank 0; None elsewhere."""
        self._r.interpolate(self._er)
        self._s.interpolate(self._es)
        n_own = self.S.dofmap.index_map.size_local
        g0 = self.S.dofmap.index_map.local_range[0]
        pts = self._r.x.array.reshape(-1, 3)[:n_own]
        val = self._s.x.array[:n_own]
        dofs = compat.cell_dofs_array(self.S)
        n_cells = self.msh.topology.index_map(2).size_local
        glob = self.S.dofmap.index_map.local_to_global(dofs[:n_cells].ravel()).reshape(-1, 4)
        comm = self.msh.comm
        parts = comm.gather((g0, pts, val, glob), root=0)
        if comm.rank != 0:
            return None
        n = sum(len(p[1]) for p in parts)
        P = np.zeros((n, 3))
        S = np.zeros(n)
        for g, p, v, _ in parts:
            P[g:g + len(p)] = p
            S[g:g + len(v)] = v
        quads = np.concatenate([q for *_, q in parts])[:, [0, 1, 3, 2]]  # DOLFINx -> VTK order
        return P, S, quads


def render(path: Path, samplers: Sequence[PlateSampler], boxes: Sequence = (),
           title: str = "", scalar_name: str = "von Mises (Pa)",
           window: tuple[int, int] = (900, 600)) -> None:
    """Write a PNG of the plates (coloured) and boxes (centre, size, rotation matrix).

    VTK's renderer aborts in a process that has loaded DOLFINx/PETSc, so rank 0 hands the
    geometry to ``_render.py`` in a fresh interpreter.
    """
    data = [s.gather() for s in samplers]
    if MPI.COMM_WORLD.rank != 0:
        return
    path = Path(path)
    npz = path.with_suffix(".npz")
    arrays = {"title": np.array(title), "scalar_name": np.array(scalar_name),
              "window": np.array(window)}
    for i, (P, S, quads) in enumerate(data):
        arrays.update({f"points{i}": P, f"scalar{i}": S, f"quads{i}": quads})
    for i, (centre, size, R) in enumerate(boxes):
        arrays.update({f"box_centre{i}": np.asarray(centre), f"box_size{i}": np.asarray(size),
                       f"box_rotation{i}": np.asarray(R)})
    np.savez(npz, **arrays)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_", "PRTE_"))}
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name("_render.py")),
                           str(npz), str(path)], capture_output=True, text=True, env=env)
    npz.unlink(missing_ok=True)
    if proc.returncode != 0:
        log.warning("picture %s not rendered: %s", path, proc.stderr[-500:])
