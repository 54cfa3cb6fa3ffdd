"""Point probes on plates: r and derived quantities at material points, gathered on rank 0."""
from __future__ import annotations

import numpy as np
import ufl
from mpi4py import MPI

from . import compat


class PlateProbes:
    """Scalar UFL quantities of a plate at material points, one compiled Expression per point.

    ``quantities`` maps names to functions of the position field r returning UFL scalars
    (e.g. ``lambda r: r[2] - X[2]``); the owner rank evaluates and rank 0 collects.
    """

    def __init__(self, msh, points: dict[str, tuple[float, float]],
                 quantities: dict[str, ufl.core.expr.Expr]) -> None:
        self.comm = msh.comm
        self.names = [f"{p}.{q}" for p in points for q in quantities]
        pts = np.array([[x, y, 0.0] for x, y in points.values()])
        cells = compat.cells_of_points(msh, pts)
        # owner: lowest rank that has the point in an owned cell
        num_owned = msh.topology.index_map(msh.topology.dim).size_local
        rank = self.comm.rank
        mine = np.where((cells >= 0) & (cells < num_owned), rank, self.comm.size)
        owner = self.comm.allreduce(mine, op=MPI.MIN)
        missing = [name for name, o in zip(points, owner) if o >= self.comm.size]
        if missing:
            raise ValueError(f"probe point(s) {missing} lie outside the plate")
        stacked = ufl.as_vector(list(quantities.values()))
        gdm = compat.geometry_dofmap(msh)
        # reference coordinates in the owner's cell, shared so that every rank compiles the
        # same Expressions (JIT compilation is collective)
        xi = np.zeros((len(pts), 2))
        for i, (o, c) in enumerate(zip(owner, cells)):
            if o == rank:
                p0 = msh.geometry.x[gdm[c, 0], :2]
                J = np.stack([msh.geometry.x[gdm[c, 1], :2] - p0,
                              msh.geometry.x[gdm[c, 2], :2] - p0], 1)
                xi[i] = np.linalg.solve(J, pts[i, :2] - p0)
        xi = self.comm.allreduce(xi, op=MPI.SUM)
        self._evals = []
        for i, (o, c) in enumerate(zip(owner, cells)):
            e = compat.expression(stacked, xi[i].reshape(1, 2))
            if o == rank:
                self._evals.append((i, e, np.array([c], dtype=np.int32)))
        self._msh = msh
        self._nq = len(quantities)
        self._npts = len(points)

    def values(self) -> np.ndarray | None:
        """All probe values (rank 0) in the order of ``names``; None on other ranks."""
        local = np.zeros((self._npts, self._nq))
        for i, e, c in self._evals:
            local[i] = compat.eval_expression(e, self._msh, c).ravel()
        total = np.zeros_like(local)
        self.comm.Reduce(local, total, op=MPI.SUM, root=0)
        return total.ravel() if self.comm.rank == 0 else None

    def sample(self) -> dict[str, float] | None:
        """``{name: value}`` of every probe (rank 0, in the order of ``names``); None on
        other ranks (collective)."""
        v = self.values()
        return None if v is None else dict(zip(self.names, v))
