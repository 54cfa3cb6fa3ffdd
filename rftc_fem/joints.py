"""Rigid bodies and constraints as global terms of the monolithic system (Eqs. 49-52, 63).

``RigidBodyTerm`` appends a body's 6 coordinates q_c with its equations of motion.
``Clamp`` ties plate nodal coordinates to a rigid body, Phi = 0 with Lagrange multipliers:
for each clamped nodal vector d (position r or a slope r_x, r_y, r_xy, in BFS units)

    position:  d - r_c - A(theta) d'  = 0,     slope:  d - A(theta) d' = 0,

d' its body-frame value from the initial configuration. Rows are scaled by ``scale``
(default E h of the plate) so that Phi and the force residuals have comparable size.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from mpi4py import MPI

from .plate import ANCF_SLOTS, Plate
from .rigid import RigidBody


class RigidBodyTerm:
    """The 6 coordinates of a rigid body and its equations of motion (computed on rank 0)."""

    size = 6

    def __init__(self, body: RigidBody) -> None:
        self.body = body
        self.offset = -1
        self._rank0 = True

    def bind(self, system, offset: int) -> None:
        self.offset = offset
        self._rank0 = system.comm.rank == 0

    @property
    def rows(self) -> np.ndarray:
        return self.offset + np.arange(6)

    def values(self) -> np.ndarray:
        return self.body.q.copy()

    def set_values(self, v: np.ndarray) -> None:
        self.body.q[:] = v

    def pattern(self):
        return [(self.rows, self.rows)] if self._rank0 else []

    def contribute(self, jacobian: bool):
        """Equations of motion and their Jacobian; nothing for a fully prescribed body (its
        rows are replaced by the identity) and no Jacobian columns of prescribed
        coordinates (their corrections vanish)."""
        free = self.body.free()
        if not self._rank0 or len(free) == 0:
            return [], []
        res = [(self.rows, self.body.residual())]
        if not jacobian:
            return res, []
        return res, [(self.rows, self.offset + free, self.body.jacobian(free))]

    def prescribed(self) -> np.ndarray:
        return self.offset + np.array(sorted(self.body.prescribed), dtype=np.int64)


def _entries(rows: np.ndarray, cols: np.ndarray, values: np.ndarray):
    """Scattered single entries (rows[k], cols[k], values[k]) as one Jacobian block of
    the bordered matrix: (n, 1) rows and columns, (n, 1, 1) values (one PETSc call)."""
    return (np.asarray(rows, np.int64)[:, None], np.asarray(cols, np.int64)[:, None],
            np.asarray(values, float)[:, None, None])


class Multipliers:
    """Lagrange multipliers ``lam`` as the global unknowns of a constraint term (no
    prescribed rows); the base of Clamp and of the linear constraints in hinges.py."""

    lam: np.ndarray

    def _init_multipliers(self, size: int) -> None:
        """``size`` multipliers at zero, not yet bound to a system."""
        self.size = int(size)
        self.lam = np.zeros(self.size)
        self.offset = -1
        self.system = None

    def bind(self, system, offset: int) -> None:
        """GlobalTerm: the multipliers are the global unknowns offset, offset + 1, ..."""
        self.offset = offset
        self.system = system
        self._bind_rows(system, offset)

    def _bind_rows(self, system, offset: int) -> None:
        raise NotImplementedError

    def values(self) -> np.ndarray:
        return self.lam.copy()

    def set_values(self, v: np.ndarray) -> None:
        self.lam[:] = v

    def prescribed(self) -> np.ndarray:
        return np.zeros(0, dtype=np.int64)


class Clamp(Multipliers):
    """Plate nodal coordinates at ``vertices`` (``slots``) clamped to a rigid body."""

    def __init__(self, plate: Plate, field: int, vertices: np.ndarray, body: RigidBodyTerm,
                 slots: Sequence[str] = ANCF_SLOTS, scale: float | None = None,
                 name: str = "clamp") -> None:
        self.plate, self.field, self.body, self.name = plate, field, body, name
        self.scale = plate.material.E * plate.material.thickness if scale is None else scale
        blocks = plate.dofs(vertices, slots)
        V = plate.V
        n_owned_blocks = V.dofmap.index_map.size_local
        blocks = blocks[blocks < n_owned_blocks]
        value_blocks = set(plate.dofs(vertices, ["r"]).tolist()) if "r" in slots else set()
        self.dofs = (blocks[:, None] * 3 + np.arange(3)).ravel()         # unrolled, owned
        self.comp = np.tile(np.arange(3), len(blocks))
        self.is_pos = np.repeat([b in value_blocks for b in blocks], 3).astype(float)
        d0 = plate.r.x.array.reshape(-1, 3)[blocks]                       # (n, 3)
        bq = body.body.q
        A0 = body.body.rotation()
        pos = np.array([b in value_blocks for b in blocks])
        local = d0 - np.where(pos[:, None], bq[:3], 0.0)
        self.d_body = np.repeat(local @ A0, 3, axis=0)                    # rows: A0^T (d0 - r_c0)
        self._kept = None                  # (angles, kinematics) of the last evaluation
        comm = plate.mesh.comm
        n = len(self.dofs)
        self.start = comm.exscan(n) or 0
        self._init_multipliers(comm.allreduce(n, op=MPI.SUM))

    def _bind_rows(self, system, offset: int) -> None:
        self._rows_q = system.field_global_indices(self.field, self.dofs)
        self._rows_l = offset + self.start + np.arange(len(self.dofs))

    def pattern(self):
        b = self.body.rows
        if len(self.dofs) == 0:
            return []
        diag_q = [(np.array([rq]), np.array([rl])) for rq, rl in zip(self._rows_q, self._rows_l)]
        diag_l = [(np.array([rl]), np.array([rq])) for rq, rl in zip(self._rows_q, self._rows_l)]
        return diag_q + diag_l + [(self._rows_l, b), (b, self._rows_l), (b[3:], b[3:])]

    def _kinematics(self, second: bool = False):
        """(A d')_c of each row, its theta-derivatives (n, 3) and, with ``second``, the
        second derivatives (n, 3, 3); kept while the body's angles are unchanged (SNES asks
        for the residual and the Jacobian at one state; a prescribed body never turns)."""
        th = self.body.body.q[3:]
        key = th.tobytes()
        kept = self._kept
        if kept is not None and kept[0] == key and (kept[1][2] is not None or not second):
            return kept[1]
        self._kept = (key, self._evaluate_kinematics(th, second))
        return self._kept[1]

    def _evaluate_kinematics(self, th: np.ndarray, second: bool):
        A, dA, ddA = self.body.body.frame.with_derivatives(th, second)
        g = np.einsum("nj,nj->n", A[self.comp], self.d_body)
        dg = np.einsum("knj,nj->nk", dA[:, self.comp], self.d_body)
        if not second:
            return g, dg, None
        ddg = np.einsum("klnj,nj->nkl", ddA[:, :, self.comp], self.d_body)
        return g, dg, ddg

    def residual_rows(self) -> np.ndarray:
        """Phi (unscaled) of the owned constraints."""
        return self._phi(self._kinematics()[0])

    def _phi(self, g: np.ndarray) -> np.ndarray:
        q = self.plate.r.x.array[self.dofs]
        rc = self.body.body.q[:3][self.comp]
        return q - self.is_pos * rc - g

    def contribute(self, jacobian: bool):
        if len(self.dofs) == 0:
            return [], []
        s = self.scale
        lam = self.lam[self.start:self.start + len(self.dofs)]
        g, dg, ddg = self._kinematics(second=jacobian)
        b = self.body.rows
        phi = self._phi(g)
        body_r = np.zeros(6)
        np.add.at(body_r, self.comp, -s * lam * self.is_pos)
        body_r[3:] = -s * (lam @ dg)
        res = [(self._rows_q, s * lam), (self._rows_l, s * phi), (b, body_r)]
        if not jacobian:
            return res, []
        n = len(self.dofs)
        blocks = [_entries(np.concatenate([self._rows_q, self._rows_l]),
                           np.concatenate([self._rows_l, self._rows_q]), np.full(2 * n, s))]
        Jlb = np.zeros((n, 6))
        Jlb[np.arange(n), self.comp] = -s * self.is_pos
        Jlb[:, 3:] = -s * dg
        blocks.append((self._rows_l, b, Jlb))
        blocks.append((b, self._rows_l, Jlb.T.copy()))
        blocks.append((b[3:], b[3:], -s * np.einsum("n,nkl->kl", lam, ddg)))
        return res, blocks

    def max_violation(self) -> float:
        """max |Phi| over all ranks (m, or BFS slope units)."""
        local = float(np.abs(self.residual_rows()).max()) if len(self.dofs) else 0.0
        return self.plate.mesh.comm.allreduce(local, op=MPI.MAX)
