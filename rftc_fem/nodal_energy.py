"""Energies of gathered nodal vectors as global terms without unknowns (Sec. 7.2): a
torsional spring about a hinge and a conservative moment on a plate edge.

- ``NodalEnergy``: an energy E(z) of nodal vectors z gathered from the plates (numpy,
  complex-safe); rank 0 adds its gradient (complex step, exact) and Hessian (central
  differences of that gradient) to the monolithic residual and matrix.
- ``TorsionalSpring``: energy sum_j w_j k/2 (phi_j - phi0_j)^2 over the hinge's node pairs,
  phi_j the fold angle between the two cross slopes about the hinge axis (w_j: the nodes'
  trapezoidal shares of the edge, sum 1, so k is the hinge's total stiffness, N m/rad).
- ``EdgeMoment``: the load potential -M sum_j w_j psi_j of a moment M about a fixed axis.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from mpi4py import MPI

from .hinges import Hinge, edge_nodes
from .plate import Plate


class NodalEnergy:
    """A global term with no unknowns: an energy E(z) of gathered nodal vectors (numpy).

    Subclasses give ``_inputs`` (per rank: field, unrolled local DOFs (n, 3), ANCF factor),
    and ``energy(z)`` with z (n_vectors, 3) in ANCF units, complex-safe. Rank 0 adds
    the gradient and Hessian (complex-step gradient, central differences of it).
    """

    size = 0

    def _setup(self, comm: MPI.Comm, inputs) -> None:
        self.comm = comm
        self._inputs = inputs  # list of (field, dofs (k, 3), factor, global ids (k,))
        self.system = None

    def bind(self, system, offset: int) -> None:
        self.system = system
        rows = []
        for field, dofs, _, ids in self._inputs:
            g = system.field_global_indices(field, dofs.ravel()).reshape(-1, 3) \
                if len(dofs) else np.zeros((0, 3), np.int64)
            rows.append((ids, g))
        ids = np.concatenate([r[0] for r in rows])
        g = np.concatenate([r[1] for r in rows])
        all_ids = np.concatenate(self.comm.allgather(ids))
        all_g = np.concatenate(self.comm.allgather(g))
        self._rows = np.zeros((len(all_ids), 3), np.int64)
        self._rows[all_ids] = all_g
        self._flat = self._rows.ravel()

    def values(self) -> np.ndarray:
        return np.zeros(0)

    def set_values(self, v: np.ndarray) -> None:
        pass

    def prescribed(self) -> np.ndarray:
        return np.zeros(0, dtype=np.int64)

    def pattern(self):
        return [(self._flat, self._flat)] if self.comm.rank == 0 else []

    def _z(self) -> np.ndarray:
        ids, vals = [], []
        for field, dofs, f, i in self._inputs:
            if len(dofs):
                vals.append(f * self.system.unknowns[field].x.array[dofs])
                ids.append(i)
        ids = np.concatenate(ids) if ids else np.zeros(0, np.int64)
        vals = np.concatenate(vals) if vals else np.zeros((0, 3))
        z = np.zeros((len(self._rows), 3))
        for i, v in zip(self.comm.allgather(ids), self.comm.allgather(vals)):
            z[i] = v
        return z

    def _scales(self) -> np.ndarray:
        s = np.zeros((len(self._rows), 3))
        for field, dofs, f, i in self._inputs:
            s[i] = f
        return self.comm.allreduce(s, op=MPI.SUM).ravel()

    def gradient(self, z: np.ndarray) -> np.ndarray:
        """dE/dz (ANCF units) by complex step."""
        h = 1e-30
        g = np.zeros(z.size)
        for k in range(z.size):
            zc = z.astype(complex).ravel()
            zc[k] += 1j * h
            g[k] = self.energy(zc.reshape(z.shape)).imag / h
        return g

    def contribute(self, jacobian: bool):
        z = self._z()
        if not hasattr(self, "_fac"):
            self._fac = self._scales()
        if self.comm.rank != 0:
            return [], []
        f = self._fac
        g = self.gradient(z)
        res = [(self._flat, f * g)]
        if not jacobian:
            return res, []
        n = z.size
        H = np.zeros((n, n))
        zf = z.ravel()
        for k in range(n):
            d = 1e-6 * max(1.0, abs(zf[k]))
            zp, zm = zf.copy(), zf.copy()
            zp[k] += d
            zm[k] -= d
            H[:, k] = (self.gradient(zp.reshape(z.shape)) - self.gradient(zm.reshape(z.shape))) / (2 * d)
        H = 0.5 * (H + H.T)
        return res, [(self._flat, self._flat, f[:, None] * H * f[None, :])]


def _fold_angle(u_a, u_b, axis):
    """Signed angle from u_a to -u_b about ``axis`` (complex-safe, rows of vectors)."""
    w = -u_b
    e = axis / np.sqrt(np.sum(axis * axis, axis=-1))[..., None]
    sn = np.sum(e * np.cross(u_a, w), axis=-1)
    cs = np.sum(u_a * w, axis=-1)
    return sn, cs


def _atan2(s, c):
    """atan2 that complex-step differentiates (real branch from numpy, derivative exact)."""
    s, c = np.asarray(s), np.asarray(c)
    if np.iscomplexobj(s) or np.iscomplexobj(c):
        base = np.arctan2(s.real, c.real)
        d = (c.real * s.imag - s.real * c.imag) / (s.real ** 2 + c.real ** 2)
        return base + 1j * d
    return np.arctan2(s, c)


class TorsionalSpring(NodalEnergy):
    """Moment k (phi - phi0) about the axis of a ``Hinge`` (energy k/2 sum_j w_j (phi_j -
    phi0_j)^2); phi0 defaults to the reference fold angle (a spring unloaded at start)."""

    def __init__(self, hinge: Hinge, stiffness: float, rest_angle: float | None = None) -> None:
        if not stiffness >= 0:
            raise ValueError(f"torsional spring stiffness must be >= 0, got {stiffness!r}")
        self.k = float(stiffness)
        comm = hinge.comm
        a, b = hinge.edges
        fa, fb = hinge.fields
        me = comm.rank
        npair = len(hinge.pairs)
        # z rows: [outward cross slope of A, along-edge slope of A, outward cross slope of B]
        inputs = []
        for off, (edge, field, slot, side) in enumerate(((a, fa, a.cross, 0),
                                                         (a, fa, a.slot, 0),
                                                         (b, fb, b.cross, 1))):
            blk, f = edge.blocks[slot]
            idx, dofs = [], []
            for k, pair in enumerate(hinge.pairs):
                r, ii = pair[2 * side], pair[2 * side + 1]
                if r == me:
                    idx.append(off * npair + k)
                    dofs.append(3 * int(blk[ii]) + np.arange(3))
            sign = edge.outward if slot == edge.cross else 1.0
            inputs.append((field, np.array(dofs, np.int64).reshape(-1, 3), sign * f,
                           np.array(idx, np.int64)))
        self._setup(comm, inputs)
        # trapezoidal weights of the pairs along the edge (A's along-edge coordinate)
        xs = np.concatenate(comm.allgather(a.X[:, a.along]))
        order_x = np.sort(xs)
        w = np.zeros(npair)
        w[1:] += 0.5 * np.diff(order_x)
        w[:-1] += 0.5 * np.diff(order_x)
        self.weights = w / w.sum()
        self.npair = npair
        self.rest_angle = rest_angle
        self.phi0 = None

    def angles(self, z: np.ndarray):
        n = self.npair
        return _fold_angle(z[:n], z[2 * n:], z[n:2 * n])

    def energy(self, z):
        sn, cs = self.angles(z)
        s0, c0 = np.sin(self.phi0), np.cos(self.phi0)
        dphi = _atan2(sn * c0 - cs * s0, cs * c0 + sn * s0)
        return 0.5 * self.k * np.sum(self.weights * dphi * dphi)

    def bind(self, system, offset: int) -> None:
        super().bind(system, offset)
        if self.phi0 is None:
            sn, cs = self.angles(self._z())
            self.phi0 = np.full(self.npair, self.rest_angle) if self.rest_angle is not None \
                else np.arctan2(sn, cs)

    def fold_angles(self) -> np.ndarray:
        """Current fold angles phi_j (rad, every rank)."""
        sn, cs = self.angles(self._z())
        return np.arctan2(sn, cs)


class EdgeMoment(NodalEnergy):
    """A conservative moment M about the fixed axis ``axis`` on a plate edge: the load
    potential -M sum_j w_j psi_j, psi_j the rotation of the edge's outward cross slope
    about the axis from its reference direction (for tests and drives)."""

    def __init__(self, plate: Plate, field: int, marker, moment: float,
                 axis: Sequence[float] = (0.0, 1.0, 0.0)) -> None:
        comm = plate.mesh.comm
        edge = edge_nodes(plate, marker)
        self.moment = float(moment)
        self.axis = np.asarray(axis, float) / np.linalg.norm(axis)
        xs = np.concatenate(comm.allgather(edge.X[:, edge.along]))
        order = np.argsort(xs, kind="stable")
        rank_of = np.concatenate([np.full(len(x), r) for r, x in
                                  enumerate(comm.allgather(edge.X))])
        local_of = np.concatenate([np.arange(len(x)) for x in comm.allgather(edge.X)])
        pos = np.empty(len(xs), np.int64)
        pos[order] = np.arange(len(xs))
        blk, f = edge.blocks[edge.cross]
        mine = rank_of == comm.rank
        ids = pos[mine]
        dofs = (3 * blk[local_of[mine]][:, None] + np.arange(3)).astype(np.int64)
        self._setup(comm, [(field, dofs, edge.outward * f, ids)])
        sx = np.sort(xs)
        w = np.zeros(len(xs))
        w[1:] += 0.5 * np.diff(sx)
        w[:-1] += 0.5 * np.diff(sx)
        self.weights = w / w.sum()
        self.ref = None

    def bind(self, system, offset: int) -> None:
        super().bind(system, offset)
        if self.ref is None:
            self.ref = self._z().copy()

    def rotations(self, z):
        e = self.axis
        sn = np.sum(e * np.cross(self.ref, z), axis=-1)
        cs = np.sum(self.ref * z, axis=-1)
        return _atan2(sn, cs)

    def energy(self, z):
        return -self.moment * np.sum(self.weights * self.rotations(z))
