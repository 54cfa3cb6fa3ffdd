"""STS (plate-plate) and STRS (plate-rigid body) frictional penalty contact (paper Sec. 3).

``Contact`` is a global term of the MonolithicSystem with no unknowns of its own: its
``contribute`` adds the contact residual (Eqs. 29, 33, 34) and its consistent Newton matrix
(complex-step derivative of each contact point's residual with respect to its 96 (STS) or
48 + 6 (STRS) coordinates) into the bordered matrix. It is also an integrator-like object for
``Simulation``: ``update()`` commits the history (contact point P_a, tangential traction
f_Ta) of every slave point, ``restore()`` drops the step's trial state.

Slave points are the Gauss points (``points_per_axis``² per cell, or a pair's own ``points``)
of the slave plate's cells owned by this rank. The master of an STS pair is a plate whose
whole configuration is gathered on every rank (allgather) so the closest point may lie in
any cell; the master of an STRS pair is a ``RigidSurface`` (planar faces fixed in a rigid
body's frame). Only the (slave point, master cell) pairs within the step's motion of each
other are projected and coupled in the matrix pattern; each state is evaluated once
(residual, then Jacobian, then commit). The pointwise law is ``forms.contact``. See docs/contact.md.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Callable, Sequence

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from forms import contact as law_forms
from forms.contact import ContactLaw

from . import compat, profiling
from .joints import RigidBodyTerm
from .plate import Plate

_H = 1e-30            # complex step
_XI_TOL = 1e-8        # a projection is inside a master cell if xi in [-tol, 1 + tol]^2
_PROJ_TOL = 1e-13     # closest-point Newton: converged when |d xi| < tol
_PROJ_ITS = 30        # ... or after this many iterations
_SAFETY = 2.0         # candidate margin: 1.25 offset + this x the last step's approach
_HORIZON = 5.0        # ... of the pairs nearer than this x the offset
_WIDE = 1.5           # a rebuilt pattern declares the couplings within this x the margin
# a control-net point moves by at most this x the largest move of its patch's coefficients
_NET_BOUND = float(np.abs(law_forms.control_net(np.eye(16))).sum(axis=1).max())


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
    points: int | None = None
    """Slave points per cell and direction of this pair (None: the Contact's)."""

    def __post_init__(self) -> None:
        if not isinstance(self.law, ContactLaw):
            raise TypeError(f"contact pair {self.label!r}: law must be a ContactLaw")
        if self.side not in (1.0, -1.0):
            raise ValueError(f"contact pair {self.label!r}: side must be +1 or -1, got {self.side!r}")
        if self.slave == self.master:
            raise ValueError(f"contact pair {self.label!r}: slave and master are the same body")
        if self.points is not None and (int(self.points) != self.points or self.points < 1):
            raise ValueError(f"contact pair {self.label!r}: points must be a positive integer, "
                             f"got {self.points!r}")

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

    def __init__(self, plate: Plate, system, fidx: int) -> None:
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
        super().__init__(plate, system, fidx)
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
        own = self.plate.r.x.array[:self.n_owned]
        vals = own if self.comm.size == 1 else np.concatenate(self.comm.allgather(own))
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
                 points_per_axis: int = 3, pattern: str = "proximity") -> None:
        if int(points_per_axis) != points_per_axis or points_per_axis < 1:
            raise ValueError(f"points_per_axis must be a positive integer, got {points_per_axis!r}")
        if pattern not in ("proximity", "dense"):
            raise ValueError(f"contact pattern must be 'proximity' or 'dense', got {pattern!r}")
        self.dense = pattern == "dense"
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
        self.points_per_axis = int(points_per_axis)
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
            slave = _PlateCells(self.bodies[p.slave], system, fields[p.slave])
            m = self.bodies[p.master]
            if isinstance(m, Plate):
                pair = _STSPair(p, slave, _ReplicatedPlate(m, system, fields[p.master]), self)
            else:
                pair = _STRSPair(p, slave, m, self)
            pair.commit(pair.configuration())
            pair.committed = pair.evaluate().state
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
        with profiling.timed("contact"):
            for pair in self._pairs:
                ev = pair.evaluate(jacobian)
                pair.trial = ev
                rows += ev.res_rows
                blocks += ev.blocks if jacobian else []
        return rows, blocks

    # -- integrator protocol ---------------------------------------------------------
    def prepare(self, h: float) -> None:
        """A step of size h begins: widen the candidate pairs if h exceeds the last step's
        (the history is that of the last accepted step)."""
        for pair in self._pairs:
            pair.prepare(h)

    def update(self) -> None:
        """Accept the step: commit contact points and tangential tractions (the evaluation of
        the converged state, cached), and the candidates of the next step."""
        for pair in self._pairs:
            pair.committed = pair.evaluate().state
            pair.trial = pair.committed
            pair.commit(pair.last_configuration)
        self._fill_pressure()

    def restore(self) -> None:
        """Reject the step: the committed history stays."""
        for pair in self._pairs:
            pair.trial = pair.committed

    # -- step limit (Simulation's step limiter hook) ----------------------------------
    omega_dt_max = 1.0
    """Largest omega_N h of a step in which a contact point opens or closes."""

    def penalty_frequency(self, label: str) -> float:
        """omega_N = sqrt(eps_N / m) of pair ``label``: a unit area of the slave on the
        penalty spring, 1/m = 1/(rho h)_slave + 1/(rho h)_master (rigid master: 0)."""
        pair = next((p for p in self.pairs if p.label == label), None)
        if pair is None:
            raise ValueError(f"no contact pair labelled {label!r}")
        inv_m = 0.0
        for name in (pair.slave, pair.master):
            b = self.bodies[name]
            if isinstance(b, Plate):
                inv_m += 1.0 / (b.material.rho * b.material.thickness)
        return float(np.sqrt(pair.law.eps_n * inv_m))

    def max_step(self) -> float:
        """omega_dt_max / omega_N of the stiffest pair in which a point of this rank changed
        between active and inactive in the step being solved (trial vs accepted state),
        inf otherwise: an impact or a release is resolved in time, a lasting contact is not
        limited."""
        h = np.inf
        for p in self._pairs:
            if p.trial is not None and p.committed is not None and \
                    np.any(p.trial.active != p.committed.active):
                h = min(h, self.omega_dt_max / self.penalty_frequency(p.pair.label))
        return h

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
@dataclass
class _Evaluation:
    """A pair's contact evaluation at one state (``key``: the coordinates and the history it
    depends on): residual rows, its Jacobian blocks once asked for, and the state (per
    slave point), made on first use by ``make_state`` when the evaluation skipped it."""

    key: bytes
    res_rows: list
    jacobian: Callable[[], list] | None = None
    blocks: list | None = None
    made: _State | None = None
    make_state: Callable[[], _State] | None = None

    @property
    def state(self) -> _State:
        if self.made is None:
            self.made = self.make_state()
        return self.made


@dataclass(frozen=True)
class _Clearance:
    """A configuration at which no point of a pair was within its margin, and by how much
    (``slack``, m): until the bodies move farther, no evaluation needs the geometry."""

    config: tuple
    margin: float
    slack: float
    arm: float = 0.0       # STRS: the largest distance of a point from the body's centre
    scale: float = field(init=False)   # 1 + the largest |coordinate| (round-off)

    def __post_init__(self) -> None:
        object.__setattr__(self, "scale", 1.0 + max(float(np.abs(x).max(initial=0.0))
                                                    for x in self.config))


def _largest_move(a: np.ndarray, b: np.ndarray) -> float:
    """max over the BFS coefficient vectors (..., 3) of |a - b|."""
    d = a - b
    return float(np.sqrt(np.max(np.einsum("...k,...k->...", d, d), initial=0.0)))


@dataclass(frozen=True)
class _Points:
    """The contact points of a pair being evaluated (n of them): the pair-specific part is
    ``site`` (STS: (xi, eta) of the closest point on the master cell; STRS: the face index)
    and ``loc_a`` (P_a of the last accepted step in the master's parametrisation: STS
    (xi, eta), STRS body-frame point; ``has_a``: there is one)."""

    index: np.ndarray      # (n,) slave point numbers
    NS: np.ndarray         # (n, 16) slave basis at the points
    w: np.ndarray          # (n,) quadrature weights
    f_ta: np.ndarray       # (n, 3) tangential traction of the last accepted step
    site: np.ndarray
    loc_a: np.ndarray
    has_a: np.ndarray      # (n,) bool
    q: np.ndarray          # (n, 48 + m) local coordinates: slave cell, then master
    rows: np.ndarray       # (n, 48 + m) their global rows

    def take(self, k: np.ndarray) -> "_Points":
        return _Points(*(getattr(self, f.name)[k] for f in fields(self)))


@dataclass(frozen=True)
class _Geometry:
    """Kinematics of contact points (..., n): slave point r_S, its projection r_P with the
    master's normal n there, the master point r_Pa touched at the last accepted step
    (Eqs. 20-25); ``loc``: the projection in the master's parametrisation if the pair
    stores it from here (STRS), ``master``: what the master's residual needs (STS: master
    basis at P, STRS: d r_P / d theta)."""

    r_s: np.ndarray
    r_p: np.ndarray
    n: np.ndarray
    r_pa: np.ndarray
    master: np.ndarray
    loc: np.ndarray | None = None


@dataclass(frozen=True)
class _Traction:
    """Law output at contact points (Eqs. 23, 27-28) and the projection to store."""

    g_n: np.ndarray
    f_t: np.ndarray
    f: np.ndarray
    active: np.ndarray
    slipping: np.ndarray
    loc: np.ndarray | None


class _PairBase:
    """The evaluation shared by STS and STRS pairs: gather, locate, gap and slip, penalty
    law, residual and complex-step Jacobian of each active point. A pair gives its master's
    part: ``configuration``, ``_key`` (what an evaluation depends on), ``_locate`` (the
    points to evaluate), ``_geometry`` (r_P, n, r_Pa) and ``_master_residual``."""

    def __init__(self, pair: ContactPair, slave: _PlateCells, owner: Contact) -> None:
        self.pair, self.slave, self.owner = pair, slave, owner
        self.law = pair.law
        self.quad_points, quad_weights = _gauss(pair.points or owner.points_per_axis)
        basis = law_forms.bfs_basis(self.quad_points[:, 0], self.quad_points[:, 1])[0]
        ng = len(quad_weights)
        self.n_cells = len(slave.blocks)
        self.n_points = self.n_cells * ng
        self.cell_of = np.repeat(np.arange(self.n_cells), ng)
        self.gauss_of = np.tile(np.arange(ng), self.n_cells)
        self.weights = np.tile(quad_weights * slave.area, self.n_cells)
        if pair.exclude is not None and self.n_points:
            X = slave.X0[self.cell_of] + self.quad_points[self.gauss_of] @ slave.J.T
            keep = ~np.asarray(pair.exclude(X), dtype=bool)
            self.cell_of, self.gauss_of = self.cell_of[keep], self.gauss_of[keep]
            self.weights = self.weights[keep]
            self.n_points = int(keep.sum())
        self.NS = basis[self.gauss_of]                             # (n, 16)
        self.committed: _State | None = None
        self._trial: _State | _Evaluation | None = None
        # |r_S(q + dq) - r_S(q)| <= basis_bound * max |dq| (coefficient vectors)
        self.basis_bound = float(np.abs(self.NS).sum(axis=1).max(initial=0.0))
        self.clearance: _Clearance | None = None
        self.slave_rows = np.unique(slave.gidx) if self.n_cells else np.zeros(0, np.int64)
        self.h: float | None = None          # size of the step under way
        self.speed = 0.0                     # approach per unit time, last step
        self.margin = 0.0                    # candidate margin of the step under way
        self.declared = np.zeros(0, np.int64)  # couplings in the matrix pattern
        self.last_configuration = None
        self._committed_configuration = None
        self._committed_distances = None
        self._cache: _Evaluation | None = None

    @property
    def trial(self) -> _State | None:
        """The state of the step being solved (an evaluation's, made when first read)."""
        t = self._trial
        return t.state if isinstance(t, _Evaluation) else t

    @trial.setter
    def trial(self, value: _State | _Evaluation | None) -> None:
        self._trial = value

    def slave_q(self) -> np.ndarray:
        return self.slave.plate.r.x.array.reshape(-1, 3)[self.slave.blocks]   # (c, 16, 3)

    def slave_points(self, qs_c: np.ndarray) -> np.ndarray:
        """r_S of every slave point (n, 3) from the slave cells' coordinates."""
        return np.einsum("ni,nic->nc", self.NS, qs_c[self.cell_of])

    def _margin(self, h: float | None) -> float:
        """Candidate margin of a step of size h: the offset (a point touches at that distance
        from the master, and stays within it while it penetrates up to twice the offset)
        with a quarter more, plus twice the approach of the last step (per unit h)."""
        return 1.25 * self.offset + _SAFETY * self.speed * (h or 0.0)

    def prepare(self, h: float) -> None:
        """A step of size h begins; candidates from the committed state for its margin."""
        self.h = h
        if self._committed_configuration is not None and self._margin(h) > self.margin:
            self._set_candidates(self._margin(h))

    def commit(self, config) -> None:
        """The accepted configuration: the approach of the last step (largest decrease of a
        point-master distance among the pairs nearer than the horizon) and the candidates
        and pattern of the next step (margin for a step as long as the last)."""
        dist = self._distances(config)
        prev = self._committed_distances
        if prev is not None and self.h:
            near = (np.isfinite(dist) & np.isfinite(prev)          # STRS: inf without a face
                    & (np.minimum(dist, prev) <= _HORIZON * self.offset))
            self.speed = float(np.max(prev[near] - dist[near], initial=0.0)) / self.h
        self._committed_configuration, self._committed_distances = config, dist
        self._set_candidates(self._margin(self.h))

    def _declare(self, needed: np.ndarray, wide: np.ndarray | None = None) -> None:
        """Keep the declared couplings a superset of ``needed``. At a commit (``wide``: the
        couplings within _WIDE x the margin) the declaration becomes ``wide`` when it misses
        one or holds more stale couplings than wide ones (a rebuild of the matrix costs an
        LU analysis; this hysteresis keeps them rare)."""
        if self.owner.dense:
            return
        missing = not np.all(np.isin(needed, self.declared))
        if wide is None:
            if not missing:
                return
            self.declared = np.union1d(self.declared, needed)
        else:
            wide = np.union1d(wide, needed)
            if not missing and len(np.setdiff1d(self.declared, wide)) <= len(wide):
                return
            self.declared = wide
        self.owner.system.request_pattern_update()

    def _cached(self, key: bytes) -> _Evaluation | None:
        """The last evaluation if its key is ``key`` bit for bit (NaN included)."""
        c = self._cache
        return c if c is not None and c.key == key else None

    def _history_key(self) -> list:
        s = self.committed
        return [] if s is None else [s.loc.ravel(), s.f_t.ravel()]

    def evaluate(self, jacobian: bool = False) -> _Evaluation:
        """The evaluation at the current state, with its Jacobian blocks if ``jacobian``; it
        is reused while coordinates and history are unchanged (SNES asks for the residual
        and then the Jacobian at one state, and the step commits the last)."""
        config = self.configuration()                                  # collective
        self.last_configuration = config
        if self.n_points == 0:
            return _Evaluation(b"", [], blocks=[], made=self._empty_state())
        ev = self._evaluation(config)
        if jacobian and ev.blocks is None:
            ev.blocks = ev.jacobian() if ev.jacobian is not None else []
        return ev

    def _history(self, state: _State) -> tuple[np.ndarray, np.ndarray]:
        """(P_a, f_Ta) of every slave point: the committed history (none yet: ``state``'s)."""
        s = self.committed if self.committed is not None else state
        return s.loc, s.f_t

    def _residual(self, pts: _Points, q: np.ndarray):
        """Residual (..., n, 48 + m) of the points at local coordinates q (..., n, 48 + m)
        and their traction: w S_cf^T (f_N + f_T) (Eqs. 29, 33, 34); complex-safe."""
        g = self._geometry(pts, q)
        f, g_n, f_t, active, slipping = law_forms.contact_traction(
            g.r_s, g.r_p, g.n, self.offset, g.r_pa - g.r_p, pts.f_ta, self.law)  # Δu_cf = -Δr_P
        fw = f * pts.w[:, None]
        res_s = pts.NS[..., :, None] * fw[..., None, :]
        res = np.concatenate([res_s.reshape(res_s.shape[:-2] + (48,)),
                              self._master_residual(g, fw)], axis=-1)
        return res, _Traction(g_n, f_t, f, active, slipping, g.loc)

    def _evaluation(self, config) -> _Evaluation:
        """The cached evaluation of ``key``; else, if the bodies are still clear of each
        other (:meth:`_clear`), one without contributions whose state is made when read
        (at the step's end: the same as a full evaluation, which would have found nothing
        within the margin either); else the full one."""
        key = self._key(config).tobytes()
        hit = self._cached(key)
        if hit is not None:
            return hit
        if self._clear(config):
            ev = self._cache = _Evaluation(key, [], blocks=[])
            ev.make_state = lambda: self._full_evaluation(config).state
            return ev
        return self._full_evaluation(config)

    def _clear(self, config) -> bool:
        """True if no point can have come within the margin since the pair's clearance was
        measured: the bound on the motion of its points (:meth:`_motion_bound`, with 1e-6
        of it and 1e-12 of the coordinates for round-off) stays below the slack."""
        c = self.clearance
        if c is None or c.margin != self.margin:
            return False
        return self._motion_bound(config, c) * (1.0 + 1e-6) + 1e-12 * c.scale < c.slack

    def _full_evaluation(self, config) -> _Evaluation:
        """Locate and evaluate the points; cached under the key after locating (the growth
        of the candidates changes it)."""
        state = self._empty_state()
        self.clearance = None
        pts = self._locate(config, state)
        ev = self._cache = _Evaluation(self._key(config).tobytes(), [], made=state)
        if pts is None:
            return ev
        res, tr = self._residual(pts, pts.q)
        k = pts.index
        if tr.loc is not None:
            state.loc[k] = tr.loc
        state.g_n[k], state.f_t[k], state.f[k] = tr.g_n, tr.f_t, tr.f
        state.active[k], state.slipping[k] = tr.active, tr.slipping
        act = np.nonzero(tr.active)[0]
        if len(act) == 0:
            return ev
        ev.res_rows = [(pts.rows[act].ravel(), res[act].ravel())]
        on = pts.take(act)
        ev.jacobian = lambda: self._jacobian_blocks(on)
        return ev

    def _jacobian_blocks(self, pts: _Points):
        """Complex-step Jacobian of each point's residual over its local coordinates."""
        n, m = pts.q.shape
        qc = np.broadcast_to(pts.q.astype(complex), (m, n, m)).copy()
        qc[np.arange(m), :, np.arange(m)] += 1j * _H
        R = self._residual(pts, qc)[0]                                 # (m, n, m)
        Jm = np.moveaxis(R.imag / _H, 0, -1)                          # (n, m, m)
        return [(pts.rows[k], pts.rows[k], Jm[k]) for k in range(n)]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, from contiguous copies of the components: numpy multiplies
    complex strided views with a rounding that depends on where the arrays sit in memory
    (np.cross does), which would make the complex-step Jacobian differ between processes."""
    a0, a1, a2 = (np.ascontiguousarray(a[..., k]) for k in range(3))
    b0, b1, b2 = (np.ascontiguousarray(b[..., k]) for k in range(3))
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


class _STSPair(_PairBase):
    """Slave plate Gauss points against the deformed bicubic surface of a master plate.

    Candidates: (slave point, master cell) pairs whose cell's control-net box lies within
    the step's margin of the point in the committed configuration, joined within a step by
    any pair that comes within the margin; only they are projected, and only their (slave
    cell, master cell) couplings are in the matrix pattern."""

    def __init__(self, pair, slave, master: _ReplicatedPlate, owner) -> None:
        super().__init__(pair, slave, owner)
        self.master = master
        hm = master.plate.material.thickness
        hs = slave.plate.material.thickness
        self.offset = 0.5 * (hm + hs)
        self.nsign = pair.side * master.orient
        self.nc = len(master.gidx)
        self.cand = np.zeros(0, np.int64)        # sorted keys point * nc + master cell
        self.cand_xi = np.zeros((0, 2))          # their last projection (warm start)
        self.cand_version = 0
        self.bound_failed = False                # _beyond_slack failed in this step

    def commit(self, config) -> None:
        """The base's commit; the next step tries the bound of _grow again."""
        super().commit(config)
        self.bound_failed = False

    def configuration(self):
        """(slave cells' q (c, 16, 3), all master cells' q (Nc, 16, 3)); collective."""
        return self.slave_q(), self.master.coordinates()

    def _empty_state(self) -> _State:
        n = self.n_points
        return _State(np.full((n, 2), np.nan), np.zeros((n, 3)), np.full(n, np.inf),
                      np.zeros((n, 3)), np.zeros(n, bool), np.zeros(n, bool))

    def pattern(self):
        if not self.n_cells:
            return []
        m = self.master
        if self.owner.dense:
            return [(self.slave_rows, m.all_rows), (m.all_rows, self.slave_rows)]
        out = []
        sc, mc = self.declared // self.nc, self.declared % self.nc
        for c in np.unique(sc):
            rows_m = np.unique(m.gidx[mc[sc == c]])
            out += [(self.slave.gidx[c], rows_m), (rows_m, self.slave.gidx[c])]
        return out

    @staticmethod
    def _box_distance(r_s: np.ndarray, qm_all: np.ndarray) -> np.ndarray:
        """Distance (n, Nc) of each point to each master cell's control-net box, oriented
        along the cell's corner edges and normal: the box contains the net's convex hull,
        hence the patch, so this never exceeds the distance to the patch (and is tight for
        a flat cell at any inclination)."""
        net = law_forms.control_net(qm_all)                            # (Nc, 16, 3)
        c = net.sum(axis=1) * (1.0 / 16.0)
        e1, e2 = net[:, 12] - net[:, 0], net[:, 3] - net[:, 0]         # corner to corner
        n = _cross(e1, e2)
        len_n, len_e1 = np.sqrt((n * n).sum(axis=1)), np.sqrt((e1 * e1).sum(axis=1))
        R = np.zeros((len(net), 3, 3))                                 # rows: box axes
        R[:, 0], R[:, 1], R[:, 2] = np.eye(3)
        ok = (len_n > 0) & (len_e1 > 0)
        if ok.any():
            t1, nn = e1[ok] / len_e1[ok, None], n[ok] / len_n[ok, None]
            R[ok, 0], R[ok, 1], R[ok, 2] = t1, _cross(nn, t1), nn
        Rt = R.transpose(0, 2, 1)
        local = np.matmul(net - c[:, None], Rt)                         # (Nc, 16, 3)
        lo, hi = local.min(axis=1), local.max(axis=1)
        x = np.matmul((r_s[:, None] - c[None]).transpose(1, 0, 2), Rt).transpose(1, 0, 2)
        d = np.maximum(np.maximum(lo[None] - x, x - hi[None]), 0.0)
        return np.sqrt(np.einsum("pck,pck->pc", d, d))

    @staticmethod
    def _beyond_slack(r_s: np.ndarray, qm_all: np.ndarray, margin: float) -> float:
        """By how much every point lies beyond ``margin`` of every master cell's control-net
        box (> 0: all beyond), by a bound that needs no box: the box of _box_distance spans
        at most the net's radius rho about its centroid along each of its axes, so it lies
        in the ball of radius sqrt(3) rho (a margin of 1e-9 of the sizes covers round-off)."""
        net = law_forms.control_net(qm_all)
        c = net.sum(axis=1) * (1.0 / 16.0)
        rho = np.sqrt(((net - c[:, None]) ** 2).sum(axis=2)).max(axis=1)
        d = r_s[:, None] - c[None]
        gap = np.sqrt((d * d).sum(axis=2)) - np.sqrt(3.0) * rho[None]
        return float(np.min(gap, initial=np.inf)
                     - (margin + 1e-9 * (margin + rho.max(initial=0.0))))

    def _clear(self, config) -> bool:
        """The base's test, while the pair has no candidates and its bound held this step."""
        return not len(self.cand) and not self.bound_failed and super()._clear(config)

    def _motion_bound(self, config, c: _Clearance) -> float:
        """How much the slack of _beyond_slack can have shrunk since ``c``: a slave point
        moves by at most basis_bound x its cells' largest coefficient move, a net point,
        hence a centroid, by NET_BOUND x the master's, a net's radius by twice that."""
        ds = _largest_move(config[0], c.config[0])
        dm = _largest_move(config[1], c.config[1])
        return self.basis_bound * ds + (1.0 + 2.0 * np.sqrt(3.0)) * _NET_BOUND * dm

    def _distances(self, config) -> np.ndarray:
        return self._box_distance(self.slave_points(config[0]), config[1])

    def _keys(self, dist: np.ndarray, margin: float) -> np.ndarray:
        """Keys of the (point, master cell) pairs within ``margin``."""
        ip, ic = np.nonzero(dist <= margin)
        return ip * self.nc + ic

    def _set_candidates(self, margin: float) -> None:
        dist = self._committed_distances
        keys = self._keys(dist, margin)
        self._replace_candidates(keys)
        self.margin = margin
        cells = self.slave_cell_pairs
        self._declare(cells(keys), cells(self._keys(dist, _WIDE * margin)))

    def slave_cell_pairs(self, keys: np.ndarray) -> np.ndarray:
        """(slave cell, master cell) keys of (point, master cell) keys."""
        return np.unique(self.cell_of[keys // self.nc] * self.nc + keys % self.nc)

    def _replace_candidates(self, keys: np.ndarray) -> None:
        """New candidate keys (sorted); the projections of kept ones stay as warm starts."""
        xi = np.full((len(keys), 2), np.nan)
        pos = np.searchsorted(self.cand, keys)
        old = pos < len(self.cand)
        old[old] = self.cand[pos[old]] == keys[old]
        xi[old] = self.cand_xi[pos[old]]
        self.cand, self.cand_xi = keys, xi
        self.cand_version += 1

    def _grow(self, r_s: np.ndarray, qm_all: np.ndarray, config) -> None:
        """Pairs that came within the margin during the step join the candidates (the motion
        exceeded the estimate): their points get the history the search at the start of the
        step would have given them, and the pattern grows. The box distances are skipped
        while a cheap bound puts every point beyond the margin (without candidates, that
        bound is the pair's clearance); once it has failed in a step (points near the
        master), it is not tried again before the next commit."""
        if not self.bound_failed:
            slack = self._beyond_slack(r_s, qm_all, self.margin)
            if slack > 0.0:
                if not len(self.cand):
                    self.clearance = _Clearance(config, self.margin, slack)
                return
            self.bound_failed = True
        new = np.setdiff1d(self._keys(self._box_distance(r_s, qm_all), self.margin), self.cand,
                           assume_unique=True)
        if not len(new):
            return
        keys = np.union1d(self.cand, new)
        s = self.committed
        if s is not None:
            pts = np.unique(new // self.nc)
            pts = pts[~np.all(np.isfinite(s.loc[pts]), axis=1)]
            sel = keys[np.isin(keys // self.nc, pts)]
            qs_c, qm_c = self._committed_configuration
            cell, xi, _ = self._closest(self.slave_points(qs_c), qm_c, sel,
                                        np.full((len(sel), 2), 0.5))
            got = np.nonzero(cell >= 0)[0]
            s.loc[got] = self.master.X0[cell[got]] + xi[got] @ self.master.J.T
        self._replace_candidates(keys)
        self._declare(self.slave_cell_pairs(keys))

    # closest point projection, batched, complex-safe
    @staticmethod
    def _projection_step(r_s, qm, xi):
        B = law_forms.bfs_basis(xi[..., 0], xi[..., 1])
        r, rx, ry, rxx, rxy, ryy = law_forms.surface(B, qm)
        d = r_s - r
        F0, F1 = law_forms.dot(d, rx), law_forms.dot(d, ry)
        K00 = -law_forms.dot(rx, rx) + law_forms.dot(d, rxx)
        K01 = -law_forms.dot(rx, ry) + law_forms.dot(d, rxy)
        K11 = -law_forms.dot(ry, ry) + law_forms.dot(d, ryy)
        det = K00 * K11 - K01 * K01
        return np.stack([-(K11 * F0 - K01 * F1) / det, -(-K01 * F0 + K00 * F1) / det], -1)

    def _project(self, r_s, qm, xi, iterations):
        """Newton on (xi, eta) of the closest point. Real: each projection until its step
        is below _PROJ_TOL; complex (the Jacobian's derivative): ``iterations`` steps."""
        if np.iscomplexobj(xi) or np.iscomplexobj(qm):
            for _ in range(iterations):
                xi = xi + self._projection_step(r_s, qm, xi)
            return xi
        xi = xi.copy()
        todo = np.arange(len(xi))
        for _ in range(iterations):
            if not len(todo):
                break
            dxi = self._projection_step(r_s[todo], qm[todo], xi[todo])
            xi[todo] += dxi
            step = np.abs(dxi).max(axis=1)
            todo = todo[np.isfinite(step) & (step >= _PROJ_TOL)]
        return xi

    def _closest(self, r_s, qm_all, keys, xi0):
        """Master cell and (xi, eta) of each point's closest point among the pairs ``keys``
        (-1: none inside its cell), and every pair's projection."""
        n = len(r_s)
        cell = np.full(n, -1)
        xi_best = np.full((n, 2), 0.5)
        if not len(keys):
            return cell, xi_best, np.zeros((0, 2))
        ip, ic = keys // self.nc, keys % self.nc
        xi = self._project(r_s[ip], qm_all[ic], xi0, _PROJ_ITS)
        inside = np.all((xi >= -_XI_TOL) & (xi <= 1 + _XI_TOL) & np.isfinite(xi), axis=1)
        r = law_forms.surface(law_forms.bfs_basis(xi[:, 0], xi[:, 1])[:1], qm_all[ic])[0]
        dist = np.where(inside, np.linalg.norm(r_s[ip] - r, axis=1), np.inf)
        order = np.lexsort((dist, ip))                  # by point, then distance
        first = order[np.r_[True, ip[order][1:] != ip[order][:-1]]]
        first = first[np.isfinite(dist[first])]
        cell[ip[first]] = ic[first]
        xi_best[ip[first]] = xi[first]
        return cell, xi_best, xi

    def _search(self, r_s, qm_all, loc_a):
        """Closest points over the candidates, warm-started from their last projection (or
        from the previous contact point, or the cell centre)."""
        xi0 = self.cand_xi.copy()
        cold = ~np.all(np.isfinite(xi0) & (np.abs(xi0 - 0.5) <= 1.5), axis=1)
        if cold.any():
            ip, ic = self.cand[cold] // self.nc, self.cand[cold] % self.nc
            guess = np.full((len(ip), 2), 0.5)
            has = np.all(np.isfinite(loc_a[ip]), axis=1)
            g = np.einsum("ij,nj->ni", self.master.Jinv, loc_a[ip] - self.master.X0[ic])
            guess[has] = np.clip(g[has], 0.0, 1.0)
            xi0[cold] = guess
        cell, xi, self.cand_xi = self._closest(r_s, qm_all, self.cand, xi0)
        return cell, xi

    def _geometry(self, pts: _Points, q: np.ndarray) -> _Geometry:
        """Closest point on the bicubic master (complex q: re-projected, 3 Newton steps)."""
        qs = q[..., :48].reshape(q.shape[:-1] + (16, 3))
        qm = q[..., 48:].reshape(q.shape[:-1] + (16, 3))
        xi, xi_a = pts.site, pts.loc_a
        if np.iscomplexobj(q):
            xi = self._project(law_forms.surface(pts.NS[None], qs)[0], qm,
                               np.broadcast_to(xi, qm.shape[:-2] + (2,)).astype(complex), 3)
        r_s = law_forms.surface(pts.NS[None], qs)[0]
        B = law_forms.bfs_basis(xi[..., 0], xi[..., 1])
        r_p, rx, ry = law_forms.surface(B[:3], qm)
        nb = _cross(rx, ry) * self.nsign
        n = nb / law_forms.norm(nb)[..., None]
        r_pa = law_forms.surface(law_forms.bfs_basis(xi_a[:, 0], xi_a[:, 1])[:1], qm)[0]
        r_pa = np.where(pts.has_a[:, None], r_pa, r_p)
        return _Geometry(r_s, r_p, n, r_pa, B[0])

    @staticmethod
    def _master_residual(g: _Geometry, fw: np.ndarray) -> np.ndarray:
        res_m = -g.master[..., :, None] * fw[..., None, :]
        return res_m.reshape(res_m.shape[:-2] + (48,))

    def _key(self, config) -> np.ndarray:
        return np.concatenate([config[0].ravel(), config[1].ravel(), *self._history_key(),
                               [self.cand_version]])

    def _locate(self, config, state: _State) -> _Points | None:
        """Closest points over the candidates (grown first if the motion outran them)."""
        qs_c, qm_all = config
        r_s = self.slave_points(qs_c)
        self._grow(r_s, qm_all, config)
        m = self.master
        loc_a, fta_all = self._history(state)
        cell, xi = self._search(r_s, qm_all, loc_a)
        found = np.nonzero(cell >= 0)[0]
        state.loc[found] = m.X0[cell[found]] + xi[found] @ m.J.T
        if len(found) == 0:
            return None
        c, sc = cell[found], self.cell_of[found]
        xi_a = np.einsum("ij,nj->ni", m.Jinv, loc_a[found] - m.X0[c])
        has_a = np.all(np.isfinite(xi_a), axis=1)
        xi_a = np.where(has_a[:, None], xi_a, 0.5)
        q = np.concatenate([qs_c[sc].reshape(-1, 48), qm_all[c].reshape(-1, 48)], axis=1)
        rows = np.concatenate([self.slave.gidx[sc], m.gidx[c]], axis=1)
        return _Points(found, self.NS[found], self.weights[found], fta_all[found], xi[found],
                       xi_a, has_a, q, rows)


class _STRSPair(_PairBase):
    """Slave plate Gauss points against the planar faces of a rigid body. Every point is
    evaluated (a face test is cheap); the matrix pattern couples the body with the slave
    cells that have a point within the step's margin of the surface."""

    def __init__(self, pair, slave, master: RigidSurface, owner) -> None:
        super().__init__(pair, slave, owner)
        self.master = master
        self.offset = 0.5 * slave.plate.material.thickness
        f = master.faces
        self.fp = np.array([x.point for x in f])
        self.fn = np.array([x.normal for x in f])
        self.ft = np.array([[x.t1, x.t2] for x in f])
        self.fh = np.array([x.half for x in f])

    def configuration(self):
        """(slave cells' q (c, 16, 3), the body's coordinates (6,))."""
        return self.slave_q(), self.master.term.body.q.copy()

    def _empty_state(self) -> _State:
        n = self.n_points
        return _State(np.full((n, 3), np.nan), np.zeros((n, 3)), np.full(n, np.inf),
                      np.zeros((n, 3)), np.zeros(n, bool), np.zeros(n, bool))

    def pattern(self):
        b = self.master.term.rows
        if not self.n_cells:
            return []
        if self.owner.dense:
            return [(self.slave_rows, b), (b, self.slave_rows), (b, b)]
        if not len(self.declared):
            return []
        rows = np.unique(self.slave.gidx[self.declared])
        return [(rows, b), (b, rows), (b, b)]

    def _body_points(self, config) -> np.ndarray:
        """rho' = A^T (r_S - r_c) of every slave point (n, 3), body frame."""
        qs_c, q_c = config
        A = self.master.term.body.rotation(q_c)
        return (self.slave_points(qs_c) - q_c[:3]) @ A

    def _distances(self, config) -> np.ndarray:
        """Signed distance (n) of each point to its face (inf: no face)."""
        face, d = self._select_faces(*self._face_coordinates(self._body_points(config)))
        return np.where(face >= 0, d, np.inf)

    def _set_candidates(self, margin: float) -> None:
        self.margin = margin
        d = self._committed_distances
        self._declare(np.unique(self.cell_of[d <= margin]),
                      np.unique(self.cell_of[d <= _WIDE * margin]))

    def _frames(self, qc):
        """A (D, 3, 3) and dA (D, 3, 3, 3) for coordinate sets qc (D, 6); complex-safe."""
        return self.master.term.body.frame.with_derivatives(qc[:, 3:])[:2]

    def _geometry(self, pts: _Points, q: np.ndarray) -> _Geometry:
        """Projection on each point's face in the body frame, rho_P = rho - ((rho - p).n) n,
        r_P = r_c + A rho_P. The body's coordinates are those of the first point (the same
        for all); without a leading axis on q, none on the result either."""
        qb = q if q.ndim == 3 else q[None]
        qs = qb[..., :48].reshape(qb.shape[:-1] + (16, 3))
        qc = qb[:, 0, 48:]
        A, dA = self._frames(qc)
        rc = qc[:, None, :3]
        r_s = np.einsum("ni,dnic->dnc", pts.NS, qs)
        rho = np.einsum("dji,dnj->dni", A, r_s - rc)           # A^T (r_S - r_c)
        p, nf = self.fp[pts.site], self.fn[pts.site]
        rho_p = rho - law_forms.dot(rho - p, nf)[..., None] * nf
        r_p = rc + np.einsum("dij,dnj->dni", A, rho_p)
        n = np.einsum("dij,nj->dni", A, nf)
        has_a = pts.has_a[:, None]
        r_pa = rc + np.einsum("dij,nj->dni", A, np.where(has_a, pts.loc_a, 0.0))
        r_pa = np.where(has_a, r_pa, r_p)
        drp = np.einsum("dkij,dnj->dnki", dA, rho_p)           # d r_P / d theta_k
        g = _Geometry(r_s, r_p, n, r_pa, drp, rho_p)
        if q.ndim == 3:
            return g
        return _Geometry(*(getattr(g, f.name)[0] for f in fields(g)))

    @staticmethod
    def _master_residual(g: _Geometry, fw: np.ndarray) -> np.ndarray:
        return np.concatenate([-fw, -np.einsum("...nki,...ni->...nk", g.master, fw)], axis=-1)

    def _face_coordinates(self, rho):
        """Per point and face (body frame): the signed distance d (n, F) from the face's
        plane along its normal, and the coordinates u (n, F, 2) along its tangents."""
        r = rho[:, None, :] - self.fp[None]
        return np.einsum("nfk,fk->nf", r, self.fn), np.einsum("nfk,fjk->nfj", r, self.ft)

    def _select_faces(self, d, u):
        """Per point the face it is closest to / least inside (max signed distance among
        faces whose extents contain its projection; -1 if none) and that distance, from
        the face coordinates (d, u) of _face_coordinates."""
        inside = np.all(np.abs(u) <= self.fh[None] + self.offset, axis=2)
        d = np.where(inside, d, -np.inf)
        face = np.argmax(d, axis=1)
        best = d[np.arange(len(d)), face]
        return np.where(np.isfinite(best), face, -1), best

    def _face_slack(self, d, u) -> float:
        """How far (body frame) every point could move and still not be near
        (_select_faces): a point is not, if some face holds it within its extents and
        beyond the margin, or if no face does both of: within its extents, within the
        margin. The slack of each is the distance to the nearest of those limits."""
        d = d - self.margin
        out = np.max(np.abs(u) - (self.fh[None] + self.offset), axis=2)   # > 0: outside
        held_beyond = np.max(np.minimum(-out, d), axis=1)
        none_near = np.min(np.maximum(out, d), axis=1)
        return float(np.min(np.maximum(held_beyond, none_near), initial=np.inf))

    def _motion_bound(self, config, c: _Clearance) -> float:
        """How far a point can have moved in the body frame since ``c``: rho = A^T (r_S -
        r_c) moves by at most |d r_S| + |d r_c| + ||dA|| |rho|, and ||dA|| <= the sum of
        the Cardan angles' changes (A is a product of three elementary rotations)."""
        ds = _largest_move(config[0], c.config[0])
        dq = config[1] - c.config[1]
        return self.basis_bound * ds + float(np.linalg.norm(dq[:3])) + \
            float(np.abs(dq[3:]).sum()) * c.arm

    def _key(self, config) -> np.ndarray:
        return np.concatenate([config[0].ravel(), config[1], *self._history_key()])

    def _locate(self, config, state: _State) -> _Points | None:
        """Each point's face; beyond the margin a point is inactive, its projection and gap
        in closed form; the points within it are evaluated."""
        qs_c, q_c = config
        rho_all = self._body_points(config)
        coords = self._face_coordinates(rho_all)
        face, dist = self._select_faces(*coords)
        near = (face >= 0) & (dist <= self.margin)
        self._declare(np.unique(self.cell_of[near]))
        far = np.nonzero((face >= 0) & ~near)[0]
        nf = self.fn[face[far]]
        state.g_n[far] = dist[far] - self.offset
        state.loc[far] = rho_all[far] - dist[far, None] * nf
        found = np.nonzero(near)[0]
        if len(found) == 0:
            arm = float(np.sqrt(np.max((rho_all * rho_all).sum(axis=1), initial=0.0)))
            self.clearance = _Clearance(config, self.margin, self._face_slack(*coords), arm)
            return None
        loc_a, fta_all = self._history(state)
        rho_a = loc_a[found]
        has_a = np.all(np.isfinite(rho_a), axis=1)
        sc, n = self.cell_of[found], len(found)
        q = np.concatenate([qs_c[sc].reshape(-1, 48), np.broadcast_to(q_c, (n, 6))], axis=1)
        rows = np.concatenate([self.slave.gidx[sc],
                               np.broadcast_to(self.master.term.rows, (n, 6))], axis=1)
        return _Points(found, self.NS[found], self.weights[found], fta_all[found],
                       face[found], rho_a, has_a, q, rows)
