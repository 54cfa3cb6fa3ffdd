"""STS (plate-plate) and STRS (plate-rigid body) frictional penalty contact (paper Sec. 3).

``Contact`` is a global term of the MonolithicSystem with no unknowns of its own: its
``contribute`` adds the contact residual (Eqs. 29, 33, 34) and its consistent Newton matrix
(complex-step derivative of each contact point's residual with respect to its 96 (STS) or
48 + 6 (STRS) coordinates) into the bordered matrix. It is also an integrator-like object for
``Simulation``: ``update()`` commits the history (contact point P_a, tangential traction
f_Ta) of every slave point, ``restore()`` drops the step's trial state.

Slave points are the Gauss points (``points_per_axis``² per cell) of the slave plate's cells
owned by this rank. The master of an STS pair is a plate whose whole configuration is
gathered on every rank (allgather) so the closest point may lie in any cell; the master of an
STRS pair is a ``RigidSurface`` (planar faces fixed in a rigid body's frame). The pointwise
law is ``forms.contact``. See docs/contact.md.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from dolfinx import common, fem
from mpi4py import MPI

from forms import contact as law_forms
from forms.contact import ContactLaw

from . import compat
from .joints import RigidBodyTerm
from .plate import Plate

log = logging.getLogger(__name__)

_H = 1e-30            # complex step
_XI_TOL = 1e-8        # a projection is inside a master cell if xi in [-tol, 1 + tol]^2


# -- bodies and pairs -----------------------------------------------------------------
@dataclass(frozen=True)
class Face:
    """A planar face in a rigid body's frame: point, unit outward normal, in-plane axes and
    half extents along them (``inf`` for an unbounded plane)."""

    point: np.ndarray
    normal: np.ndarray
    t1: np.ndarray
    t2: np.ndarray
    half: tuple[float, float]


def _unit(v, what):
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    if v.shape != (3,) or not n > 0:
        raise ValueError(f"{what} must be a non-zero 3-vector, got {v!r}")
    return v / n


def _face(point, normal, half=(np.inf, np.inf)) -> Face:
    n = _unit(normal, "face normal")
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1)
    return Face(np.asarray(point, float), n, t1, np.cross(n, t1), tuple(half))


class RigidSurface:
    """The contact surface of a rigid body (an STRS master): planar faces in its frame."""

    def __init__(self, term: RigidBodyTerm, faces: Sequence[Face]) -> None:
        if not isinstance(term, RigidBodyTerm):
            raise TypeError(f"RigidSurface needs a RigidBodyTerm, got {type(term).__name__}")
        if not faces:
            raise ValueError(f"rigid surface of {term.body.name!r} has no faces")
        self.term = term
        self.faces = list(faces)
        self.name = term.body.name

    @classmethod
    def plane(cls, term: RigidBodyTerm, point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0)):
        """An unbounded plane through ``point`` with outward ``normal`` (body frame)."""
        return cls(term, [_face(point, normal)])

    @classmethod
    def box(cls, term: RigidBodyTerm, half_sizes, center=(0.0, 0.0, 0.0)):
        """The 6 faces of a box with ``half_sizes`` about ``center`` (body frame)."""
        hs = np.asarray(half_sizes, float)
        if hs.shape != (3,) or not np.all(hs > 0):
            raise ValueError(f"box half sizes must be 3 positive numbers, got {half_sizes!r}")
        faces = []
        for k in range(3):
            for s in (1.0, -1.0):
                n = s * np.eye(3)[k]
                f = _face(np.asarray(center) + n * hs[k], n)
                half = (float(np.abs(f.t1) @ hs), float(np.abs(f.t2) @ hs))
                faces.append(Face(f.point, f.normal, f.t1, f.t2, half))
        return cls(term, faces)


@dataclass(frozen=True)
class ContactPair:
    """A slave plate against a master (plate or rigid surface), both named.

    ``side`` (STS only): +1 if the slave lies on the side of the master's n = r_x × r_y,
    -1 on the other side.
    """

    slave: str
    master: str
    law: ContactLaw
    side: float = 1.0
    name: str = ""
    exclude: Callable[[np.ndarray], np.ndarray] | None = None
    """Slave points whose material coordinates (n, 2) it marks True take no part (e.g. the
    band along a hinge where the stowed panels are closer than their thickness)."""

    def __post_init__(self) -> None:
        if not isinstance(self.law, ContactLaw):
            raise TypeError(f"contact pair {self.label!r}: law must be a ContactLaw")
        if self.side not in (1.0, -1.0):
            raise ValueError(f"contact pair {self.label!r}: side must be +1 or -1, got {self.side!r}")
        if self.slave == self.master:
            raise ValueError(f"contact pair {self.label!r}: slave and master are the same body")

    @property
    def label(self) -> str:
        return self.name or f"{self.slave}->{self.master}"


# -- shared geometry of a slave plate ---------------------------------------------------
def _gauss(n: int):
    x, w = np.polynomial.legendre.leggauss(n)
    t, wt = 0.5 * (x + 1.0), 0.5 * w
    xi, eta = np.meshgrid(t, t, indexing="ij")
    return np.stack([xi.ravel(), eta.ravel()], axis=1), np.outer(wt, wt).ravel()


class _PlateCells:
    """Cells of a plate in one field of the system: blocks, global rows, origin (material)."""

    def __init__(self, plate: Plate, system, fidx: int, owned_only: bool) -> None:
        msh = plate.mesh
        n_own = msh.topology.index_map(msh.topology.dim).size_local
        blocks = compat.cell_dofs_array(plate.V)[:n_own]
        self.blocks = blocks
        self.unrolled = (3 * blocks[:, :, None] + np.arange(3)).reshape(len(blocks), 48)
        self.gidx = system.field_global_indices(fidx, self.unrolled).reshape(len(blocks), 48)
        gdm = compat.geometry_dofmap(msh)[:n_own]
        self.X0 = msh.geometry.x[gdm[:, 0], :2].copy() if n_own else np.zeros((0, 2))
        J = plate.frame.jacobian
        self.J, self.Jinv = J, np.linalg.inv(J)
        self.area = abs(np.linalg.det(J))
        self.orient = float(np.sign(np.linalg.det(J)))  # r_xi x r_eta = orient |J| r_x x r_y
        self.plate = plate


class _ReplicatedPlate(_PlateCells):
    """All cells of a master plate with their current coordinates on every rank."""

    def __init__(self, plate: Plate, system, fidx: int) -> None:
        super().__init__(plate, system, fidx, owned_only=True)
        comm = plate.mesh.comm
        self.comm = comm
        self.gidx = np.concatenate(comm.allgather(self.gidx)).reshape(-1, 48)
        self.X0 = np.concatenate(comm.allgather(self.X0)).reshape(-1, 2)
        self.n_owned = plate.V.dofmap.index_map.size_local * 3
        g_own = system.field_global_indices(fidx, np.arange(self.n_owned))
        g_all = np.concatenate(comm.allgather(g_own))
        order = np.argsort(g_all)
        self.pos = order[np.searchsorted(g_all[order], self.gidx)]
        self.all_rows = np.unique(self.gidx)

    def coordinates(self) -> np.ndarray:
        """q of every master cell (Nc, 16, 3)."""
        vals = np.concatenate(self.comm.allgather(self.plate.r.x.array[:self.n_owned]))
        return vals[self.pos].reshape(-1, 16, 3)


# -- the contact term ----------------------------------------------------------------
@dataclass
class _State:
    """Per slave point: master location (STS: material coords; STRS: body-frame point),
    tangential traction, gap, traction, flags."""

    loc: np.ndarray
    f_t: np.ndarray
    g_n: np.ndarray
    f: np.ndarray
    active: np.ndarray
    slipping: np.ndarray


class Contact:
    """STS / STRS contact of several ``pairs`` between named ``bodies`` (plates, rigid
    surfaces) as a size-0 global term and an integrator-like history holder."""

    size = 0

    def __init__(self, bodies: Sequence[Plate | RigidSurface], pairs: Sequence[ContactPair],
                 points_per_axis: int = 3) -> None:
        if int(points_per_axis) != points_per_axis or points_per_axis < 1:
            raise ValueError(f"points_per_axis must be a positive integer, got {points_per_axis!r}")
        if not pairs:
            raise ValueError("Contact needs at least one contact pair (a scene without contact "
                             "pairs should not create a Contact term)")
        self.bodies: dict[str, Plate | RigidSurface] = {}
        for b in bodies:
            if not isinstance(b, (Plate, RigidSurface)):
                raise TypeError(f"contact bodies are Plate or RigidSurface, got {type(b).__name__}")
            if b.name in self.bodies:
                raise ValueError(f"two contact bodies are named {b.name!r}")
            self.bodies[b.name] = b
        names = sorted(self.bodies)
        for p in pairs:
            for role in ("slave", "master"):
                nm = getattr(p, role)
                if nm not in self.bodies:
                    raise ValueError(f"contact pair {p.label!r}: no body named {nm!r} "
                                     f"(bodies: {names})")
            if not isinstance(self.bodies[p.slave], Plate):
                raise ValueError(f"contact pair {p.label!r}: the slave {p.slave!r} must be a plate")
        self.pairs = list(pairs)
        self.quad_points, self.quad_weights = _gauss(int(points_per_axis))
        self.basis = law_forms.bfs_basis(self.quad_points[:, 0], self.quad_points[:, 1])[0]
        self.system = None
        self._pairs: list[_PairBase] = []
        self._pressure: dict[str, fem.Function] = {}

    # -- GlobalTerm protocol ---------------------------------------------------------
    def bind(self, system, offset: int) -> None:
        self.system = system
        fields = {}
        for name, b in self.bodies.items():
            if isinstance(b, Plate):
                idx = [i for i, u in enumerate(system.unknowns) if u is b.r]
                if not idx:
                    raise RuntimeError(f"contact body {name!r}: its position r is not an "
                                       "unknown of the system")
                fields[name] = idx[0]
            elif not any(t is b.term for t in system.terms):
                raise RuntimeError(f"contact body {name!r}: its RigidBodyTerm is not a global "
                                   "term of the system")
        self._pairs = []
        for p in self.pairs:
            slave = _PlateCells(self.bodies[p.slave], system, fields[p.slave], owned_only=True)
            m = self.bodies[p.master]
            if isinstance(m, Plate):
                pair = _STSPair(p, slave, _ReplicatedPlate(m, system, fields[p.master]), self)
            else:
                pair = _STRSPair(p, slave, m, self)
            pair.committed = pair.evaluate()[0]
            pair.trial = pair.committed
            self._pairs.append(pair)
        self._fill_pressure()

    def values(self) -> np.ndarray:
        return np.zeros(0)

    def set_values(self, v) -> None:
        pass

    def prescribed(self) -> np.ndarray:
        return np.zeros(0, dtype=np.int64)

    def pattern(self):
        out = []
        for pair in self._pairs:
            out += pair.pattern()
        return out

    def contribute(self, jacobian: bool):
        rows, blocks = [], []
        with common.Timer("~rftc: contact"):
            for pair in self._pairs:
                state, r, b = pair.evaluate(jacobian)
                pair.trial = state
                rows += r
                blocks += b
        return rows, blocks

    # -- integrator protocol ---------------------------------------------------------
    def prepare(self, h: float) -> None:
        """Nothing to predict: the history is that of the last accepted step."""

    def update(self) -> None:
        """Accept the step: commit contact points and tangential tractions."""
        for pair in self._pairs:
            pair.committed = pair.evaluate()[0]
            pair.trial = pair.committed
        self._fill_pressure()

    def restore(self) -> None:
        """Reject the step: the committed history stays."""
        for pair in self._pairs:
            pair.trial = pair.committed

    def state(self) -> dict[str, np.ndarray]:
        """The committed history of every pair (checkpoint): per slave point its master
        location, tangential traction, gap, traction and active / slipping flags."""
        return {f"{k}.{name}": getattr(pair.committed, name)
                for k, pair in enumerate(self._pairs) for name in _State.__dataclass_fields__}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`state` (after ``bind``)."""
        for k, pair in enumerate(self._pairs):
            pair.committed = _State(**{name: np.array(state[f"{k}.{name}"])
                                       for name in _State.__dataclass_fields__})
            pair.trial = pair.committed
        self._fill_pressure()

    # -- diagnostics -----------------------------------------------------------------
    def pressure(self, name: str) -> fem.Function:
        """Contact pressure (Pa) on plate ``name`` as a slave, cellwise (DG0): the |normal
        traction| of the cell's contact points integrated over the cell, per cell area, in
        the accepted state; kept current by ``update()`` (for the XDMF output)."""
        if name not in self._pressure:
            if not isinstance(self.bodies.get(name), Plate):
                raise ValueError(f"contact pressure: no plate named {name!r} "
                                 f"(bodies: {sorted(self.bodies)})")
            msh = self.bodies[name].mesh
            self._pressure[name] = fem.Function(compat.dg0_space(msh),
                                                name=f"{name}_contact_pressure")
            self._fill_pressure()
        return self._pressure[name]

    def _fill_pressure(self) -> None:
        for name, f in self._pressure.items():
            f.x.array[:] = 0.0
            cells = compat.cell_dofs_array(f.function_space)[:, 0]
            for p in self._pairs:
                if p.pair.slave != name or p.committed is None or not p.n_points:
                    continue
                s = p.committed
                tn = np.linalg.norm(s.f - s.f_t, axis=1)
                per_cell = np.bincount(p.cell_of, weights=p.weights * tn, minlength=p.n_cells)
                f.x.array[cells[:p.n_cells]] += per_cell / p.slave.area
            f.x.scatter_forward()

    def summary(self, label: str | None = None) -> dict:
        """Totals of the accepted state of a pair (all ranks): normal and tangential force
        on the slave (N), smallest gap (m), active and slipping point counts."""
        if self.system is None:
            raise RuntimeError("Contact.summary() before the contact term was bound to a system")
        pairs = [p for p in self._pairs if label is None or p.pair.label == label]
        if not pairs:
            raise ValueError(f"no contact pair labelled {label!r}")
        comm = self.system.comm
        fn, ft, gmin, na, ns = np.zeros(3), np.zeros(3), np.inf, 0, 0
        for p in pairs:
            s, w = p.committed, p.weights
            fnp = s.f - s.f_t
            fn -= (w[:, None] * fnp).sum(axis=0)   # force on the slave = - residual traction
            ft -= (w[:, None] * s.f_t).sum(axis=0)
            if s.active.any():
                gmin = min(gmin, float(s.g_n[s.active].min()))
            na += int(s.active.sum())
            ns += int(s.slipping.sum())
        return {"normal_force": comm.allreduce(fn, op=MPI.SUM),
                "tangential_force": comm.allreduce(ft, op=MPI.SUM),
                "min_gap": comm.allreduce(gmin, op=MPI.MIN),
                "active": comm.allreduce(na, op=MPI.SUM),
                "slipping": comm.allreduce(ns, op=MPI.SUM)}


# -- pairs -------------------------------------------------------------------------
class _PairBase:
    def __init__(self, pair: ContactPair, slave: _PlateCells, owner: Contact) -> None:
        self.pair, self.slave, self.owner = pair, slave, owner
        self.law = pair.law
        ng = len(owner.quad_weights)
        self.n_cells = len(slave.blocks)
        self.n_points = self.n_cells * ng
        self.cell_of = np.repeat(np.arange(self.n_cells), ng)
        self.gauss_of = np.tile(np.arange(ng), self.n_cells)
        self.weights = np.tile(owner.quad_weights * slave.area, self.n_cells)
        if pair.exclude is not None and self.n_points:
            X = slave.X0[self.cell_of] + owner.quad_points[self.gauss_of] @ slave.J.T
            keep = ~np.asarray(pair.exclude(X), dtype=bool)
            self.cell_of, self.gauss_of = self.cell_of[keep], self.gauss_of[keep]
            self.weights = self.weights[keep]
            self.n_points = int(keep.sum())
        self.NS = owner.basis[self.gauss_of]                       # (n, 16)
        self.committed: _State | None = None
        self.trial: _State | None = None
        self.slave_rows = np.unique(slave.gidx) if self.n_cells else np.zeros(0, np.int64)

    def slave_q(self) -> np.ndarray:
        return self.slave.plate.r.x.array.reshape(-1, 3)[self.slave.blocks]   # (c, 16, 3)

    def _jacobian_blocks(self, res_fun, q_local, rows):
        """Complex-step Jacobian of res_fun over the local coordinates (n, m)."""
        n, m = q_local.shape
        qc = np.broadcast_to(q_local.astype(complex), (m, n, m)).copy()
        qc[np.arange(m), :, np.arange(m)] += 1j * _H
        R = res_fun(qc)                                                # (m, n, m_res)
        Jm = np.moveaxis(R.imag / _H, 0, -1)                          # (n, m_res, m)
        return [(rows[k], rows[k], Jm[k]) for k in range(n)]


class _STSPair(_PairBase):
    """Slave plate Gauss points against the deformed bicubic surface of a master plate."""

    def __init__(self, pair, slave, master: _ReplicatedPlate, owner) -> None:
        super().__init__(pair, slave, owner)
        self.master = master
        hm = master.plate.material.thickness
        hs = slave.plate.material.thickness
        self.offset = 0.5 * (hm + hs)
        self.nsign = pair.side * master.orient

    def pattern(self):
        if not self.n_cells:
            return []
        return [(self.slave_rows, self.master.all_rows), (self.master.all_rows, self.slave_rows)]

    # closest point projection, batched, complex-safe
    def _project(self, r_s, qm, xi, iterations):
        for _ in range(iterations):
            B = law_forms.bfs_basis(xi[..., 0], xi[..., 1])
            S = law_forms.surface(B, qm)
            r, rx, ry, rxx, rxy, ryy = S
            d = r_s - r
            F0, F1 = law_forms.dot(d, rx), law_forms.dot(d, ry)
            K00 = -law_forms.dot(rx, rx) + law_forms.dot(d, rxx)
            K01 = -law_forms.dot(rx, ry) + law_forms.dot(d, rxy)
            K11 = -law_forms.dot(ry, ry) + law_forms.dot(d, ryy)
            det = K00 * K11 - K01 * K01
            dxi = np.stack([-(K11 * F0 - K01 * F1) / det, -(-K01 * F0 + K00 * F1) / det], -1)
            xi = xi + dxi
            if not np.iscomplexobj(xi) and (len(xi) == 0 or np.abs(dxi).max() < 1e-13):
                break
        return xi

    def _search(self, r_s, qm_all, loc_a):
        """Master cell and (xi, eta) of each slave point's closest point (-1: none)."""
        n = len(r_s)
        cell = np.full(n, -1)
        xi_best = np.full((n, 2), 0.5)
        if n == 0 or len(qm_all) == 0:
            return cell, xi_best
        verts = qm_all[:, [0, 4, 8, 12], :]                                  # (Nc, 4, 3)
        lo, hi = verts.min(axis=1), verts.max(axis=1)
        diam = np.linalg.norm(hi - lo, axis=1)
        margin = (self.offset + 0.25 * diam)[:, None]
        cand = np.all((r_s[:, None, :] >= lo[None] - margin[None]) &
                      (r_s[:, None, :] <= hi[None] + margin[None]), axis=2)   # (n, Nc)
        ip, ic = np.nonzero(cand)
        if len(ip) == 0:
            return cell, xi_best
        m = self.master
        xi0 = np.full((len(ip), 2), 0.5)
        has = np.all(np.isfinite(loc_a[ip]), axis=1)
        guess = np.einsum("ij,nj->ni", m.Jinv, loc_a[ip] - m.X0[ic])
        xi0[has] = np.clip(guess[has], 0.0, 1.0)
        xi = self._project(r_s[ip], qm_all[ic], xi0, 30)
        inside = np.all((xi >= -_XI_TOL) & (xi <= 1 + _XI_TOL) & np.isfinite(xi), axis=1)
        r = law_forms.surface(law_forms.bfs_basis(xi[:, 0], xi[:, 1])[:1], qm_all[ic])[0]
        dist = np.where(inside, np.linalg.norm(r_s[ip] - r, axis=1), np.inf)
        best = np.full(n, np.inf)
        for k in np.argsort(-dist):          # smallest distance written last
            if np.isfinite(dist[k]) and dist[k] <= best[ip[k]]:
                best[ip[k]] = dist[k]
                cell[ip[k]] = ic[k]
                xi_best[ip[k]] = xi[k]
        return cell, xi_best

    def _residual(self, NS, qs, qm, xi, xi_a, has_a, f_ta, w):
        """Residual (..., n, 96) of contact points and their state; complex-safe."""
        if np.iscomplexobj(qm) or np.iscomplexobj(qs):
            xi = self._project(law_forms.surface(NS[None], qs)[0], qm,
                               np.broadcast_to(xi, qm.shape[:-2] + (2,)).astype(complex), 3)
        r_s = law_forms.surface(NS[None], qs)[0]
        B = law_forms.bfs_basis(xi[..., 0], xi[..., 1])
        r_p, rx, ry = law_forms.surface(B[:3], qm)
        nb = np.cross(rx, ry) * self.nsign
        n = nb / law_forms.norm(nb)[..., None]
        r_pa = law_forms.surface(law_forms.bfs_basis(xi_a[:, 0], xi_a[:, 1])[:1], qm)[0]
        r_pa = np.where(has_a[:, None], r_pa, r_p)
        du = r_pa - r_p                                   # Δu_cf = -Δr_P (Eqs. 24-25)
        f, g_n, f_t, active, slipping = law_forms.contact_traction(
            r_s, r_p, n, self.offset, du, f_ta, self.law)
        fw = f * w[:, None]
        res_s = NS[..., :, None] * fw[..., None, :]
        res_m = -B[0][..., :, None] * fw[..., None, :]
        res = np.concatenate([res_s.reshape(res_s.shape[:-2] + (48,)),
                              res_m.reshape(res_m.shape[:-2] + (48,))], axis=-1)
        return res, g_n, f_t, f, active, slipping

    def evaluate(self, jacobian: bool = False):
        m = self.master
        qm_all = m.coordinates()                                           # collective
        qs_c = self.slave_q()
        n = self.n_points
        state = _State(np.full((n, 2), np.nan), np.zeros((n, 3)), np.full(n, np.inf),
                       np.zeros((n, 3)), np.zeros(n, bool), np.zeros(n, bool))
        if n == 0:
            return state, [], []
        qs = qs_c[self.cell_of]
        r_s = np.einsum("ni,nic->nc", self.NS, qs)
        loc_a = self.committed.loc if self.committed is not None else state.loc
        fta_all = self.committed.f_t if self.committed is not None else state.f_t
        cell, xi = self._search(r_s, qm_all, loc_a)
        found = np.nonzero(cell >= 0)[0]
        state.loc[found] = m.X0[cell[found]] + xi[found] @ m.J.T
        if len(found) == 0:
            return state, [], []
        c = cell[found]
        xi_a = np.einsum("ij,nj->ni", m.Jinv, loc_a[found] - m.X0[c])
        has_a = np.all(np.isfinite(xi_a), axis=1)
        xi_a = np.where(has_a[:, None], xi_a, 0.5)
        args = (self.NS[found], qs[found], qm_all[c], xi[found], xi_a, has_a, fta_all[found],
                self.weights[found])
        res, g_n, f_t, f, active, slipping = self._residual(*args)
        state.g_n[found], state.f_t[found], state.f[found] = g_n, f_t, f
        state.active[found], state.slipping[found] = active, slipping
        act = np.nonzero(active)[0]
        if len(act) == 0:
            return state, [], []
        pts = found[act]
        rows = np.concatenate([self.slave.gidx[self.cell_of[pts]], m.gidx[c[act]]], axis=1)
        res_rows = [(rows.ravel(), res[act].ravel())]
        if not jacobian:
            return state, res_rows, []
        q_local = np.concatenate([qs[pts].reshape(-1, 48), qm_all[c[act]].reshape(-1, 48)], 1)
        NS, xi_p, xi_ap, hap, fta, w = (a[act] for a in (args[0], args[3], xi_a, has_a,
                                                         args[6], args[7]))

        def fun(qc):
            return self._residual(NS, qc[..., :48].reshape(qc.shape[:-1] + (16, 3)),
                                  qc[..., 48:].reshape(qc.shape[:-1] + (16, 3)),
                                  xi_p, xi_ap, hap, fta, w)[0]

        return state, res_rows, self._jacobian_blocks(fun, q_local, rows)


class _STRSPair(_PairBase):
    """Slave plate Gauss points against the planar faces of a rigid body."""

    def __init__(self, pair, slave, master: RigidSurface, owner) -> None:
        super().__init__(pair, slave, owner)
        self.master = master
        self.offset = 0.5 * slave.plate.material.thickness
        f = master.faces
        self.fp = np.array([x.point for x in f])
        self.fn = np.array([x.normal for x in f])
        self.ft = np.array([[x.t1, x.t2] for x in f])
        self.fh = np.array([x.half for x in f])

    def pattern(self):
        b = self.master.term.rows
        if not self.n_cells:
            return []
        return [(self.slave_rows, b), (b, self.slave_rows), (b, b)]

    def _frames(self, qc):
        """A (D, 3, 3) and dA (D, 3, 3, 3) for coordinate sets qc (D, 6); complex-safe."""
        frame = self.master.term.body.frame
        A, dA = [], []
        for q in qc:
            A.append(frame.matrix(q[3:]))
            dA.append(frame.derivatives(q[3:])[0])
        return np.array(A), np.array(dA)

    def _residual(self, NS, qs, qc, face, rho_a, has_a, f_ta, w):
        """Residual (D, n, 54) for qs (D, n, 16, 3), qc (D, 6); complex-safe."""
        A, dA = self._frames(qc)
        rc = qc[:, None, :3]
        r_s = np.einsum("ni,dnic->dnc", NS, qs)
        rho = np.einsum("dji,dnj->dni", A, r_s - rc)           # A^T (r_S - r_c)
        p, nf = self.fp[face], self.fn[face]
        rho_p = rho - law_forms.dot(rho - p, nf)[..., None] * nf
        r_p = rc + np.einsum("dij,dnj->dni", A, rho_p)
        n = np.einsum("dij,nj->dni", A, nf)
        r_pa = rc + np.einsum("dij,nj->dni", A, np.where(has_a[:, None], rho_a, 0.0))
        r_pa = np.where(has_a[:, None], r_pa, r_p)
        du = r_pa - r_p
        f, g_n, f_t, active, slipping = law_forms.contact_traction(
            r_s, r_p, n, self.offset, du, f_ta, self.law)
        fw = f * w[:, None]
        res_s = (NS[:, :, None] * fw[..., None, :]).reshape(fw.shape[:-1] + (48,))
        drp = np.einsum("dkij,dnj->dnki", dA, rho_p)           # d r_P / d theta_k
        res_c = np.concatenate([-fw, -np.einsum("dnki,dni->dnk", drp, fw)], axis=-1)
        return np.concatenate([res_s, res_c], -1), g_n, f_t, f, active, slipping, rho_p

    def _select_faces(self, rho):
        """Per point the face it is closest to / least inside (max signed distance among
        faces whose extents contain its projection); -1 if none."""
        d = np.einsum("nfk,fk->nf", rho[:, None, :] - self.fp[None], self.fn)
        u = np.einsum("nfk,fjk->nfj", rho[:, None, :] - self.fp[None], self.ft)
        inside = np.all(np.abs(u) <= self.fh[None] + self.offset, axis=2)
        d = np.where(inside, d, -np.inf)
        face = np.argmax(d, axis=1)
        return np.where(np.isfinite(d[np.arange(len(d)), face]), face, -1)

    def evaluate(self, jacobian: bool = False):
        term = self.master.term
        q_c = term.body.q.copy()
        n = self.n_points
        state = _State(np.full((n, 3), np.nan), np.zeros((n, 3)), np.full(n, np.inf),
                       np.zeros((n, 3)), np.zeros(n, bool), np.zeros(n, bool))
        if n == 0:
            return state, [], []
        qs = self.slave_q()[self.cell_of]
        r_s = np.einsum("ni,nic->nc", self.NS, qs)
        A = term.body.rotation()
        face = self._select_faces((r_s - q_c[:3]) @ A)
        found = np.nonzero(face >= 0)[0]
        if len(found) == 0:
            return state, [], []
        loc_a = self.committed.loc if self.committed is not None else state.loc
        fta_all = self.committed.f_t if self.committed is not None else state.f_t
        rho_a = loc_a[found]
        has_a = np.all(np.isfinite(rho_a), axis=1)
        args = (self.NS[found], qs[found][None], q_c[None], face[found], rho_a, has_a,
                fta_all[found], self.weights[found])
        res, g_n, f_t, f, active, slipping, rho_p = self._residual(*args)
        state.loc[found] = rho_p[0]
        state.g_n[found], state.f_t[found], state.f[found] = g_n[0], f_t[0], f[0]
        state.active[found], state.slipping[found] = active[0], slipping[0]
        act = np.nonzero(active[0])[0]
        if len(act) == 0:
            return state, [], []
        pts = found[act]
        b = term.rows
        rows = np.concatenate([self.slave.gidx[self.cell_of[pts]],
                               np.broadcast_to(b, (len(pts), 6))], axis=1)
        res_rows = [(rows.ravel(), res[0][act].ravel())]
        if not jacobian:
            return state, res_rows, []
        NS, fc, ra, ha, fta, w = (a[act] for a in (args[0], args[3], rho_a, has_a, args[6],
                                                   args[7]))
        qsa = qs[pts].reshape(-1, 48)
        n_act = len(pts)
        # 48 slave directions (A real) + 6 rigid directions, each over all points
        D = 54
        qs_d = np.broadcast_to(qsa.astype(complex), (D, n_act, 48)).copy()
        qs_d[np.arange(48), :, np.arange(48)] += 1j * _H
        qc_d = np.broadcast_to(q_c.astype(complex), (D, 6)).copy()
        qc_d[48 + np.arange(6), np.arange(6)] += 1j * _H
        R = self._residual(NS, qs_d.reshape(D, n_act, 16, 3), qc_d, fc, ra, ha, fta, w)[0]
        Jm = np.moveaxis(R.imag / _H, 0, -1)                              # (n, 54, 54)
        return state, res_rows, [(rows[k], rows[k], Jm[k]) for k in range(n_act)]
