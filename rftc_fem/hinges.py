"""Hinges, guide wires, prescribed motion and torsional springs as global terms (Sec. 7.2).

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
- ``TorsionalSpring``: energy sum_j w_j k/2 (phi_j - phi0_j)^2 over the hinge's node pairs,
  phi_j the fold angle between the two cross slopes about the hinge axis (w_j: the nodes'
  trapezoidal shares of the edge, sum 1, so k is the hinge's total stiffness, N m/rad). A
  numpy term on gathered nodal slopes: gradient by complex step (exact), Hessian by central
  differences of that gradient.
"""
from __future__ import annotations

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
        for f in np.unique(self._field):
            m = self._field == f
            self._rows_q[m] = system.field_global_indices(int(f), self._dof[m])
        self._rows_l = offset + self._row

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
        for f in np.unique(self._field):
            m = self._field == f
            vals[m] = self.system.unknowns[int(f)].x.array[self._dof[m]]
        return vals

    def contribute(self, jacobian: bool):
        s = self.scale
        res = []
        if len(self._dof):
            res.append((self._rows_q, s * self._coef * self.lam[self._row]))
            res.append((self._rows_l, s * self._coef * self._q()))
        if self.comm.rank == 0:
            res.append((self.offset + np.arange(self.size), -s * self.g))
        if not jacobian:
            return res, []
        if not len(self._dof):
            return res, []
        return res, [_entries(np.concatenate([self._rows_q, self._rows_l]),
                              np.concatenate([self._rows_l, self._rows_q]),
                              np.tile(s * self._coef, 2))]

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


def _edge_nodes(plate: Plate, marker) -> dict:
    """Every rank's view of a straight plate edge: owned node positions, blocks, slopes."""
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
    return {"verts": verts, "X": X, "pos": R[blocks["r"][0]], "blocks": blocks,
            "slot": slot, "cross": cross, "outward": outward, "along": along,
            "slope": R[blocks[slot][0]] * blocks[slot][1]}


def _pair(comm, a: dict, b: dict, tol: float):
    """Match edge nodes of A and B by reference position: global list of pairs.

    Returns (pairs, order): pairs[k] = (rank_a, i_a, rank_b, i_b), sorted by A's material
    along-edge coordinate (independent of the partition)."""
    pa = comm.allgather(a["pos"])
    pb = comm.allgather(b["pos"])
    xa = comm.allgather(a["X"][:, a["along"]])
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
        a, b = _edge_nodes(plate_a, marker_a), _edge_nodes(plate_b, marker_b)
        self.edges = (a, b)
        self.pairs = _pair(comm, a, b, tol)
        # along-edge directions must agree (or be opposite): sign from the reference slopes
        sa = np.concatenate(comm.allgather(a["slope"]))
        sb = np.concatenate(comm.allgather(b["slope"]))
        ia = {(r, i): k for k, (r, i) in enumerate(
            [(r, i) for r, P in enumerate(comm.allgather(a["pos"])) for i in range(len(P))])}
        ib = {(r, i): k for k, (r, i) in enumerate(
            [(r, i) for r, P in enumerate(comm.allgather(b["pos"])) for i in range(len(P))])}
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
                        blk, f = a["blocks"]["r" if slot_key == "r" else a["slot"]]
                        entries.append((row, field_a, 3 * int(blk[i]) + c, f))
                    if rb == me:
                        blk, f = b["blocks"]["r" if slot_key == "r" else b["slot"]]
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
    edge = _edge_nodes(plate, marker)
    return Clamp(plate, field, plate.vertices_where(marker), body, slots=("r", edge["slot"]),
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
        for off, (edge, field, slot, side) in enumerate(((a, fa, a["cross"], 0),
                                                         (a, fa, a["slot"], 0),
                                                         (b, fb, b["cross"], 1))):
            blk, f = edge["blocks"][slot]
            idx, dofs = [], []
            for k, pair in enumerate(hinge.pairs):
                r, ii = pair[2 * side], pair[2 * side + 1]
                if r == me:
                    idx.append(off * npair + k)
                    dofs.append(3 * int(blk[ii]) + np.arange(3))
            sign = edge["outward"] if slot == edge["cross"] else 1.0
            inputs.append((field, np.array(dofs, np.int64).reshape(-1, 3), sign * f,
                           np.array(idx, np.int64)))
        self._setup(comm, inputs)
        # trapezoidal weights of the pairs along the edge (A's along-edge coordinate)
        xs = np.concatenate(comm.allgather(a["X"][:, a["along"]]))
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
        edge = _edge_nodes(plate, marker)
        self.moment = float(moment)
        self.axis = np.asarray(axis, float) / np.linalg.norm(axis)
        xs = np.concatenate(comm.allgather(edge["X"][:, edge["along"]]))
        order = np.argsort(xs, kind="stable")
        rank_of = np.concatenate([np.full(len(x), r) for r, x in
                                  enumerate(comm.allgather(edge["X"]))])
        local_of = np.concatenate([np.arange(len(x)) for x in comm.allgather(edge["X"])])
        pos = np.empty(len(xs), np.int64)
        pos[order] = np.arange(len(xs))
        blk, f = edge["blocks"][edge["cross"]]
        mine = rank_of == comm.rank
        ids = pos[mine]
        dofs = (3 * blk[local_of[mine]][:, None] + np.arange(3)).astype(np.int64)
        self._setup(comm, [(field, dofs, edge["outward"] * f, ids)])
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
