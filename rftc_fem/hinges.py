"""Hinges, guide wires and prescribed motion: linear constraints with Lagrange multipliers
(Sec. 7.2).

Constraints Phi(q, t) = 0 enforced with Lagrange multipliers bordering the monolithic
matrix, like ``joints.Clamp``. Every constraint here except the panel-to-body hinge is
*linear* in the plate's nodal coordinates, Phi_k = sum_j c_kj q_j - g_k(t), so one class,
``LinearConstraints``, holds them: each rank adds the terms of the DOFs it owns (the rows of
a hinge couple two meshes whose DOFs may live on different ranks), rank 0 adds -g_k.

- ``Hinge`` (revolute joint about a shared straight edge of two panels): at matching edge
  nodes r_A = r_B and the along-edge ANCF slope (r_y for an edge x = const) of A equals
  that of B. With both, the Hermite edge curves coincide; the cross slopes r_x and the
  mixed slope r_xy = d/dy r_x stay free, so the panels fold freely about the edge.
  BFS DOFs are reference derivatives: the slope rows compare f_A q_A with f_B q_B, f the
  ``CellFrame.to_ancf`` factors of each panel.
- ``body_hinge``: the same joint between a panel edge and a rigid body: r = r_c + A d',
  r_y = A e' at the edge nodes -- ``joints.Clamp`` restricted to the slots (r, along-edge
  slope); nothing else to write.
- ``GuideWire``: a vertex of a plate on a fixed line p0 + s e: n_i . (r - p0) = 0 for the
  two unit normals n_1, n_2 of e.
- ``FixedPoint``: a vertex held at a point p, or moved along p(t): r - p(t) = 0.
- ``PrescribedDisplacement``: e . (r - p0) = d(t) at a vertex (a coordinate, or the
  position along a wire).

``Edge`` (from ``edge_nodes``) is a rank's view of a straight plate edge, shared with the
nodal energies on edges (``nodal_energy.py``: torsional springs, edge moments).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from mpi4py import MPI

from .elements import vertex_dofs
from .joints import Clamp, Multipliers, RigidBodyTerm, _entries
from .plate import Plate

SLOT_COLUMN = {"r": 0, "r_x": 1, "r_y": 2, "r_xy": 3}


def _node_data(plate: Plate, vertices: np.ndarray, slot: str):
    """(owned blocks (n,), ANCF factor) of ``slot`` at local ``vertices`` owned here."""
    perm, factor = plate.frame.to_ancf()
    k = SLOT_COLUMN[slot]
    blocks = vertex_dofs(plate.V, np.asarray(vertices, dtype=np.int32))[:, perm[k]] \
        if len(vertices) else np.zeros(0, np.int32)
    return blocks, float(factor[k])


def _owned(plate: Plate, blocks: np.ndarray) -> np.ndarray:
    return np.asarray(blocks) < plate.V.dofmap.index_map.size_local


def _vertex_at(plate: Plate, point: Sequence[float], tol: float = 1e-8) -> np.ndarray:
    """Owned local vertex at material ``point`` (0 or 1 entries); exactly one rank has it."""
    p = np.asarray(point, float)
    verts = plate.vertices_where(lambda x: np.isclose(x[0], p[0], atol=tol)
                                 & np.isclose(x[1], p[1], atol=tol))
    if len(verts):
        blocks, _ = _node_data(plate, verts, "r")
        verts = verts[_owned(plate, blocks)][:1]
    count = plate.mesh.comm.allreduce(len(verts), op=MPI.SUM)
    if count != 1:
        raise ValueError(f"plate {plate.name!r}: material point {tuple(p)} is not a mesh vertex")
    return verts


class LinearConstraints(Multipliers):
    """Phi_k = sum_j c_kj q_j - g_k(t) = 0 with multipliers (a GlobalTerm).

    ``entries``: this rank's (row, field, unrolled local DOF, coefficient), owned DOFs only;
    ``rhs(t)``: the n_rows values g(t) (every rank computes them, rank 0 adds them).
    Rows are scaled by ``scale`` (N/m^2-like: E h of the plate) as in ``Clamp``.
    """

    def __init__(self, comm: MPI.Comm, n_rows: int, entries, rhs: Callable[[float], np.ndarray],
                 scale: float, name: str) -> None:
        if not scale > 0:
            raise ValueError(f"{name}: scale must be positive, got {scale!r}")
        self.comm = comm
        self.name = name
        self._init_multipliers(n_rows)
        e = list(entries)
        self._row = np.array([x[0] for x in e], dtype=np.int64)
        self._field = np.array([x[1] for x in e], dtype=np.int64)
        self._dof = np.array([x[2] for x in e], dtype=np.int64)
        self._coef = np.array([x[3] for x in e], dtype=float)
        self._rhs = rhs
        self.t = 0.0
        self.g = np.asarray(rhs(0.0), float).reshape(self.size)
        self.scale = float(scale)

    # -- GlobalTerm ---------------------------------------------------------------------
    def _bind_rows(self, system, offset: int) -> None:
        self._rows_q = np.zeros(len(self._dof), dtype=np.int64)
        self._by_field = []                   # (field, entries on it, their DOFs)
        for f in np.unique(self._field):
            m = np.nonzero(self._field == f)[0]
            self._rows_q[m] = system.field_global_indices(int(f), self._dof[m])
            self._by_field.append((int(f), m, self._dof[m]))
        self._rows_l = offset + self._row
        s = self.scale                        # the Jacobian's entries are constant
        self._jacobian = [_entries(np.concatenate([self._rows_q, self._rows_l]),
                                   np.concatenate([self._rows_l, self._rows_q]),
                                   np.tile(s * self._coef, 2))] if len(self._dof) else []

    def set_time(self, t: float) -> None:
        """g <- g(t) for the step being solved."""
        self.t = t
        self.g = np.asarray(self._rhs(t), float).reshape(self.size)

    def pattern(self):
        out = [(np.array([rq]), np.array([rl])) for rq, rl in zip(self._rows_q, self._rows_l)]
        out += [(np.array([rl]), np.array([rq])) for rq, rl in zip(self._rows_q, self._rows_l)]
        if self.comm.rank == 0:  # the multiplier rows' diagonal, so every row exists
            rows = self.offset + np.arange(self.size)
            out += [(np.array([r]), np.array([r])) for r in rows]
        return out

    def _q(self) -> np.ndarray:
        vals = np.zeros(len(self._dof))
        for f, m, dofs in self._by_field:
            vals[m] = self.system.unknowns[f].x.array[dofs]
        return vals

    def contribute(self, jacobian: bool):
        s = self.scale
        res = []
        if len(self._dof):
            res.append((self._rows_q, s * self._coef * self.lam[self._row]))
            res.append((self._rows_l, s * self._coef * self._q()))
        if self.comm.rank == 0:
            res.append((self.offset + np.arange(self.size), -s * self.g))
        return res, self._jacobian if jacobian else []

    # -- diagnostics --------------------------------------------------------------------
    def residual(self) -> np.ndarray:
        """Phi (unscaled, all rows, every rank); needs ``bind``."""
        if self.system is None:
            raise RuntimeError(f"{self.name}: residual() before the term is bound to a system")
        part = np.zeros(self.size)
        if len(self._dof):
            np.add.at(part, self._row, self._coef * self._q())
        return self.comm.allreduce(part, op=MPI.SUM) - self.g

    def max_violation(self) -> float:
        """max |Phi| (m, or ANCF slope units)."""
        return float(np.abs(self.residual()).max()) if self.size else 0.0


@dataclass(frozen=True)
class Edge:
    """A rank's view of a straight plate edge: its owned nodes, in this rank's order."""

    verts: np.ndarray                          # owned local vertices (n,)
    X: np.ndarray                              # their material coordinates (n, 2)
    pos: np.ndarray                            # their reference positions (n, 3)
    blocks: dict[str, tuple[np.ndarray, float]]  # slot -> (DOF blocks (n,), ANCF factor)
    slot: str                                  # the along-edge slope ("r_y" or "r_x")
    cross: str                                 # the cross slope
    outward: float                             # +1 on the max edge, -1 on the min edge
    along: int                                 # the material axis along the edge
    slope: np.ndarray                          # reference along-edge slopes (n, 3), ANCF


def edge_nodes(plate: Plate, marker) -> Edge:
    """The straight edge of ``plate`` whose vertices ``marker`` selects (collective)."""
    comm = plate.mesh.comm
    verts = plate.vertices_where(marker)
    pos_b, _ = _node_data(plate, verts, "r")
    own = _owned(plate, pos_b)
    verts = verts[own]
    X = plate.vertex_coordinates(verts) if len(verts) else np.zeros((0, 2))
    allX = np.concatenate(comm.allgather(X))
    if len(allX) < 2:
        raise ValueError(f"plate {plate.name!r}: the hinge edge has fewer than two vertices")
    span = allX.max(axis=0) - allX.min(axis=0)
    const_axis = int(np.argmin(span))
    if span[const_axis] > 1e-10 * span.max():
        raise ValueError(f"plate {plate.name!r}: hinge edge vertices are not on a line x = const "
                         "or y = const")
    along = 1 - const_axis
    slot = "r_y" if along == 1 else "r_x"
    cross = "r_x" if along == 1 else "r_y"
    # outward sign of the cross slope: +1 on the max edge, -1 on the min edge
    lo = plate.vertex_coordinates(np.arange(plate.mesh.topology.index_map(0).size_local,
                                            dtype=np.int32))
    lo_min = comm.allreduce(lo[:, const_axis].min() if len(lo) else np.inf, op=MPI.MIN)
    outward = -1.0 if np.isclose(allX[0, const_axis], lo_min) else 1.0
    blocks = {s: _node_data(plate, verts, s) for s in ("r", slot, cross)}
    R = plate.R.x.array.reshape(-1, 3)
    return Edge(verts, X, R[blocks["r"][0]], blocks, slot, cross, outward, along,
                R[blocks[slot][0]] * blocks[slot][1])


def _pair(comm, a: Edge, b: Edge, tol: float):
    """Match edge nodes of A and B by reference position: global list of pairs.

    Returns (pairs, order): pairs[k] = (rank_a, i_a, rank_b, i_b), sorted by A's material
    along-edge coordinate (independent of the partition)."""
    pa = comm.allgather(a.pos)
    pb = comm.allgather(b.pos)
    xa = comm.allgather(a.X[:, a.along])
    A = [(r, i, p, x) for r, (P, Xs) in enumerate(zip(pa, xa)) for i, (p, x) in enumerate(zip(P, Xs))]
    B = [(r, i, p) for r, P in enumerate(pb) for i, p in enumerate(P)]
    if len(A) != len(B):
        raise ValueError(f"hinge edges have {len(A)} and {len(B)} nodes; they must match")
    Bpos = np.array([p for _, _, p in B])
    A.sort(key=lambda e: e[3])
    pairs = []
    for ra, ia, p, _ in A:
        d = np.linalg.norm(Bpos - p, axis=1)
        j = int(np.argmin(d))
        if d[j] > tol:
            raise ValueError(f"hinge: no node of the second edge at {p} (nearest {d[j]:.3g} m)")
        pairs.append((ra, ia, B[j][0], B[j][1]))
    return pairs


class Hinge(LinearConstraints):
    """Revolute joint between edge ``marker_a`` of plate A and ``marker_b`` of plate B.

    The edges must coincide in the reference configuration, node by node (matched by
    position within ``tol``). Rows per node pair: 3 position, 3 along-edge slope (ANCF).
    """

    def __init__(self, plate_a: Plate, field_a: int, marker_a, plate_b: Plate, field_b: int,
                 marker_b, scale: float | None = None, tol: float = 1e-8,
                 name: str = "hinge") -> None:
        comm = plate_a.mesh.comm
        self.plates = (plate_a, plate_b)
        self.fields = (field_a, field_b)
        a, b = edge_nodes(plate_a, marker_a), edge_nodes(plate_b, marker_b)
        self.edges = (a, b)
        self.pairs = _pair(comm, a, b, tol)
        # along-edge directions must agree (or be opposite): sign from the reference slopes
        sa = np.concatenate(comm.allgather(a.slope))
        sb = np.concatenate(comm.allgather(b.slope))
        ia = {(r, i): k for k, (r, i) in enumerate(
            [(r, i) for r, P in enumerate(comm.allgather(a.pos)) for i in range(len(P))])}
        ib = {(r, i): k for k, (r, i) in enumerate(
            [(r, i) for r, P in enumerate(comm.allgather(b.pos)) for i in range(len(P))])}
        ra, i0, rb, j0 = self.pairs[0]
        self.sign = float(np.sign(sa[ia[(ra, i0)]] @ sb[ib[(rb, j0)]]))
        if self.sign == 0.0:
            raise ValueError(f"{name}: along-edge slopes of the two panels are orthogonal")
        me = comm.rank
        entries = []
        for k, (ra, i, rb, j) in enumerate(self.pairs):
            for s_idx, slot_key in enumerate(("r", "slot")):
                for c in range(3):
                    row = (2 * k + s_idx) * 3 + c
                    if ra == me:
                        blk, f = a.blocks["r" if slot_key == "r" else a.slot]
                        entries.append((row, field_a, 3 * int(blk[i]) + c, f))
                    if rb == me:
                        blk, f = b.blocks["r" if slot_key == "r" else b.slot]
                        sg = 1.0 if slot_key == "r" else self.sign
                        entries.append((row, field_b, 3 * int(blk[j]) + c, -sg * f))
        n = 6 * len(self.pairs)
        m = plate_a.material
        super().__init__(comm, n, entries, lambda t: np.zeros(n),
                         m.E * m.thickness if scale is None else scale, name)


def body_hinge(plate: Plate, field: int, marker, body: RigidBodyTerm,
               scale: float | None = None, name: str = "body_hinge") -> Clamp:
    """Revolute joint between a plate edge and a rigid body: ``Clamp`` of the edge's
    positions and along-edge slopes (r = r_c + A d', r_s = A e'); the cross slope is free."""
    edge = edge_nodes(plate, marker)
    return Clamp(plate, field, plate.vertices_where(marker), body, slots=("r", edge.slot),
                 scale=scale, name=name)


def _unit_normals(direction) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    e = np.asarray(direction, float)
    if e.shape != (3,) or not np.linalg.norm(e) > 0:
        raise ValueError(f"direction must be a nonzero 3-vector, got {direction!r}")
    e = e / np.linalg.norm(e)
    t = np.eye(3)[int(np.argmin(np.abs(e)))]
    n1 = np.cross(e, t)
    n1 /= np.linalg.norm(n1)
    return e, n1, np.cross(e, n1)


class GuideWire(LinearConstraints):
    """The vertex of ``plate`` at material ``point`` moves on the line p0 + s ``direction``."""

    def __init__(self, plate: Plate, field: int, point: Sequence[float], origin: Sequence[float],
                 direction: Sequence[float], scale: float | None = None,
                 name: str = "guide_wire") -> None:
        self.plate = plate
        self.origin = np.asarray(origin, float)
        self.direction, n1, n2 = _unit_normals(direction)
        self.normals = np.stack([n1, n2])
        v = _vertex_at(plate, point)
        entries = []
        if len(v):
            blk, _ = _node_data(plate, v, "r")
            for row, n in enumerate(self.normals):
                entries += [(row, field, 3 * int(blk[0]) + c, n[c]) for c in range(3)]
        g = self.normals @ self.origin
        m = plate.material
        super().__init__(plate.mesh.comm, 2, entries, lambda t: g,
                         m.E * m.thickness if scale is None else scale, name)


class FixedPoint(LinearConstraints):
    """The vertex of ``plate`` at material ``point`` is held at ``position`` (a fixed point of
    Eq. 49), or follows ``position(t)`` (a prescribed point motion); 3 rows r - p(t) = 0."""

    def __init__(self, plate: Plate, field: int, point: Sequence[float],
                 position: Sequence[float] | Callable[[float], Sequence[float]],
                 scale: float | None = None, name: str = "fixed_point") -> None:
        self.plate = plate
        if callable(position):
            self.position = position
        else:
            p = np.asarray(position, float)
            if p.shape != (3,):
                raise ValueError(f"{name}: position must be 3 numbers, got {position!r}")
            self.position = lambda t: p
        v = _vertex_at(plate, point)
        entries = []
        if len(v):
            blk, _ = _node_data(plate, v, "r")
            entries = [(c, field, 3 * int(blk[0]) + c, 1.0) for c in range(3)]
        m = plate.material
        super().__init__(plate.mesh.comm, 3, entries,
                         lambda t: np.asarray(self.position(t), float),
                         m.E * m.thickness if scale is None else scale, name)


class PrescribedDisplacement(LinearConstraints):
    """direction . (r - origin) = value(t) at the vertex of ``plate`` at material ``point``."""

    def __init__(self, plate: Plate, field: int, point: Sequence[float],
                 value: Callable[[float], float], direction: Sequence[float] = (1.0, 0.0, 0.0),
                 origin: Sequence[float] = (0.0, 0.0, 0.0), scale: float | None = None,
                 name: str = "drive") -> None:
        self.plate = plate
        self.value = value
        e, _, _ = _unit_normals(direction)
        self.direction = e
        o = np.asarray(origin, float)
        v = _vertex_at(plate, point)
        entries = []
        if len(v):
            blk, _ = _node_data(plate, v, "r")
            entries = [(0, field, 3 * int(blk[0]) + c, e[c]) for c in range(3)]
        m = plate.material
        super().__init__(plate.mesh.comm, 1, entries, lambda t: np.array([e @ o + value(t)]),
                         m.E * m.thickness if scale is None else scale, name)
