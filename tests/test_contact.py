"""STS / STRS frictional penalty contact (paper Sec. 3) against closed forms.

Scenes in contact_case.py: a 0.5 m square plate (rho h = 5.4 kg/m^2, 2x2 cells, 3x3 slave
points per cell) on a rigid plane or on an equal plate; eps_N = eps_T = 1e5 N/m^3 (Sec. 7.2).
"""
import json
import subprocess
import sys
from math import comb

import numpy as np
import pytest
import ufl
from mpi4py import MPI

import contact_case as cc
from forms.contact import ContactLaw, bfs_basis, control_net
from forms.plate import gravity_work
from rftc_fem import compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.contact import Contact, ContactPair, RigidSurface, _STSPair
from rftc_fem.joints import RigidBodyTerm
from rftc_fem.newton import NewtonSolver
from rftc_fem.plate import Plate, rectangle
from rftc_fem.rigid import RigidBody
from rftc_fem.script_runs import child_env

from conftest import MPIRUN_VARS, ROOT

G, EPS, MAT = cc.G, cc.EPS, cc.MAT


def test_bfs_basis_matches_basix():
    pts = np.random.default_rng(1).random((9, 2))
    ref = compat._bfs_basix_element().tabulate(2, pts)[..., 0]
    assert np.abs(bfs_basis(pts[:, 0], pts[:, 1]) - ref).max() < 1e-12


# -- bad input --------------------------------------------------------------------------
@pytest.mark.parametrize("name,value", [("eps_n", -1.0), ("eps_t", 0.0), ("mu_s", -0.1),
                                        ("mu_d", -0.2)])
def test_law_refuses_bad_parameters(name, value):
    kw = dict(eps_n=1e5, eps_t=1e5, mu_s=0.3, mu_d=0.3)
    kw[name] = value
    with pytest.raises(ValueError, match=name):
        ContactLaw(**kw)


def test_pair_points_must_be_a_positive_integer():
    with pytest.raises(ValueError, match="points must be a positive integer"):
        ContactPair("plate", "ground", ContactLaw(EPS, EPS, 0.3), points=0)


def test_pair_naming_missing_body_is_refused():
    plate = Plate(rectangle(MPI.COMM_WORLD, 0.5, 0.5, 1, 1), MAT, name="panel")
    ground = RigidSurface.plane(cc.fixed_body("ground"))
    with pytest.raises(ValueError, match="no body named 'hub'"):
        Contact([plate, ground], [ContactPair("panel", "hub", ContactLaw(1e5, 1e5))])
    with pytest.raises(ValueError, match="slave .* must be a plate"):
        Contact([plate, ground], [ContactPair("ground", "panel", ContactLaw(1e5, 1e5))])
    with pytest.raises(ValueError, match="at least one contact pair"):
        Contact([plate, ground], [])


# -- consistent linearisation ----------------------------------------------------------
def _fd_check(system):
    """max |J - FD(J)| / max |J| of the assembled Newton matrix (central differences)."""
    x = system.x.duplicate()
    system.gather(x)
    b0 = system.b.duplicate()
    system.jacobian(None, x, system.A, system.A)
    Jd = system.A.convert("dense").getDenseArray().copy() if system.comm.size == 1 else None
    n = x.getSize()
    Jfd = np.zeros((n, n))
    step = 1e-7
    x0 = x.getArray().copy()
    for j in range(n):
        for s in (1.0, -1.0):
            arr = x0.copy()
            arr[j] += s * step
            x.setArray(arr)
            system.residual(None, x, b0)
            Jfd[:, j] += s * b0.getArray() / (2 * step)
    x.setArray(x0)
    system.scatter(x)
    return np.abs(Jd - Jfd).max() / np.abs(Jd).max()


@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="dense comparison in serial")
def test_jacobian_matches_finite_differences_strs_moving_body():
    """Penetrating, slipping plate on a free, rotated rigid box: plate-hub coupling blocks."""
    h = MAT.thickness
    plate = Plate(rectangle(MPI.COMM_WORLD, 0.5, 0.5, 1, 1), MAT, name="plate",
                  initial=lambda X: ufl.as_vector([X[0], X[1] + 0.1 * X[0], 0.3 * X[0] * X[1]]))
    hub = RigidBody("hub", 10.0, [1.0, 2.0, 3.0], position=(0.25, 0.25, -0.48),
                    angles=(0.05, -0.1, 0.2))
    term = RigidBodyTerm(hub)
    contact = Contact([plate, RigidSurface.box(term, (1.0, 1.0, 0.5 + 0.5 * h))],
                      [ContactPair("plate", "hub", ContactLaw(1e7, 1e7, 0.3, 0.2))])
    F = plate.elastic_residual()
    system = MonolithicSystem([plate.r], [F], [], global_terms=[term, contact])
    p = contact._pairs[0]
    p.committed.f_t[:] = np.linspace(0.0, 4e4, 9)[:, None] * [1.0, 0.5, 0.0]  # some slip
    p.committed.loc[:] += 2e-3
    err = _fd_check(system)
    s = p.evaluate().state
    assert s.active.sum() > 0 and s.slipping.sum() > 0 and (~s.slipping[s.active]).sum() > 0
    assert err < 1e-6


def _curved_sliding_pair(cells: int):
    """A curved slave plate (cells x cells) pressed into a curved master, with a history
    (tangential tractions growing over the points, last contact points 2 mm away) under
    which points stick and slip: (contact, system, the STS pair)."""
    h = MAT.thickness
    lower = Plate(rectangle(MPI.COMM_WORLD, 0.5, 0.5, cells, cells), MAT, name="lower",
                  initial=lambda X: ufl.as_vector([X[0], X[1], 0.05 * X[0] * X[1]]))
    upper = Plate(rectangle(MPI.COMM_WORLD, 0.4, 0.4, cells, cells, origin=(0.05, 0.05)), MAT,
                  name="upper", initial=lambda X: ufl.as_vector(
                      [X[0] + 0.01 * X[1], X[1], 0.5 * h + 0.04 * X[0] * X[1] + 0.02 * X[0]**2]))
    contact = Contact([lower, upper], [ContactPair("upper", "lower", ContactLaw(1e7, 1e7, 0.3))])
    system = MonolithicSystem([lower.r, upper.r], [lower.elastic_residual(),
                                                   upper.elastic_residual()], [],
                              global_terms=[contact])
    p = contact._pairs[0]
    p.committed.f_t[:] = np.linspace(0.0, 4e4, p.n_points)[:, None] * [1.0, 0.5, 0.0]
    p.committed.loc[:] -= 2e-3
    return contact, system, p


@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="dense comparison in serial")
def test_jacobian_matches_finite_differences_sts():
    """A curved slave plate pressed into a curved master: master-slave coupling blocks."""
    contact, system, p = _curved_sliding_pair(1)
    s = p.evaluate().state
    assert s.active.sum() > 0 and s.slipping.sum() > 0
    assert _fd_check(system) < 1e-6


def _contact_only(contact, system):
    """Dense contact residual (n) and Jacobian (n, n) from the term's rows and blocks."""
    n = system.size
    r, J = np.zeros(n), np.zeros((n, n))
    rows, _ = contact.contribute(jacobian=False)
    for idx, vals in rows:
        np.add.at(r, idx, vals)
    for ri, ci, vals in contact.contribute(jacobian=True)[1]:
        J[np.ix_(ri, ci)] += vals
    return r, J


@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="dense comparison in serial")
def test_contact_jacobian_matches_finite_differences_of_contact_residual():
    """The contact term alone: its complex-step blocks against central differences of its
    residual rows (curved, sliding STS pair over 2x2 master cells; 60 coupled columns); the
    Jacobian reuses the residual's evaluation at the same state, a new state is evaluated
    anew."""
    contact, system, p = _curved_sliding_pair(2)
    x = system.x.duplicate()
    system.gather(x)
    x0 = x.getArray().copy()
    r0, J = _contact_only(contact, system)
    s = p.trial
    assert s.active.sum() > 0 and s.slipping.sum() > 0
    assert contact.contribute(jacobian=True)[1] and p.trial is s      # the same evaluation
    step, Jfd = 1e-7, np.zeros_like(J)
    cols = np.random.default_rng(0).choice(np.nonzero(np.abs(J).max(axis=0))[0], 60,
                                           replace=False)
    for j in cols:
        for sign in (1.0, -1.0):
            arr = x0.copy()
            arr[j] += sign * step
            x.setArray(arr)
            system.scatter(x)
            Jfd[:, j] += sign * _contact_only(contact, system)[0] / (2 * step)
    x.setArray(x0)
    system.scatter(x)
    # evaluated anew (a stale evaluation would be off by ~ J * step)
    assert np.abs(_contact_only(contact, system)[0] - r0).max() < 1e-12 * np.abs(r0).max()
    assert np.abs(J[:, cols] - Jfd[:, cols]).max() < 1e-6 * np.abs(J).max()


def _placed(a: np.ndarray, offset: int) -> np.ndarray:
    """A copy of a in a buffer that starts ``offset`` bytes past a 64-byte boundary."""
    buf = np.empty(a.nbytes + 128, dtype=np.uint8)
    out = np.ndarray(a.shape, a.dtype, buffer=buf, offset=(-buf.ctypes.data) % 64 + offset)
    out[...] = a
    return out


@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="one rank's points")
def test_contact_bits_do_not_depend_on_where_the_arrays_sit_in_memory():
    """The curved, sliding STS pair: its points' residual and complex-step Jacobian are the
    same to the last bit with the points' arrays at every 8-byte offset from a 64-byte
    boundary, between other allocations. numpy rounds strided complex products (np.cross)
    and BLAS products (np.tensordot) by a path chosen from the addresses; this made two
    processes of the same deployment differ from the first contact on (1e-18 m, growing)."""
    contact, _, p = _curved_sliding_pair(2)
    pts = p._locate(p.configuration(), p._empty_state())
    assert pts is not None and len(pts.index) > 8
    results = set()
    for k, offset in enumerate(8 * np.tile(np.arange(8), 4)):
        held = [np.empty(37 * k + 501 * j + 1) for j in range(k)]   # shifts the next ones
        moved = type(pts)(*(_placed(np.asarray(getattr(pts, f)), int(offset))
                            for f in pts.__dataclass_fields__))
        res = p._residual(moved, moved.q)[0]
        jac = np.array([b[2] for b in p._jacobian_blocks(moved)])
        results.add((res.tobytes(), jac.tobytes()))
        held.clear()
    assert len(results) == 1


def _csr(A):
    """(set of stored (row, col), dense values) of a serial PETSc matrix."""
    ai, aj, av = A.getValuesCSR()
    rows = np.repeat(np.arange(len(ai) - 1), np.diff(ai))
    D = np.zeros(A.getSize())
    D[rows, aj] = av
    return set(zip(rows.tolist(), aj.tolist())), D


@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="dense comparison in serial")
def test_sparse_pattern_holds_every_nonzero_of_the_dense_pattern():
    """A plate dropped at 0.5 m/s (4 mm a step) onto a plate from 5 mm between mid-surfaces,
    beyond the first step's candidate margin (2.5 mm): contact becomes active within the
    first step, so the pattern grows during its Newton iterations, and the run equals the
    dense-pattern run (every slave row coupled with every master row): same histories, and
    at the end the same Jacobian entry by entry with no non-zero outside the sparse pattern,
    which stores fewer entries."""
    kw = dict(t_end=0.024, dt=8e-3, v0=0.5, gap0=3e-3, step_limit=False)  # contact within step 1
    sparse, dense = cc.drop(**kw), cc.drop(**kw, pattern="dense")
    assert sparse["status"] == dense["status"] == "completed"
    assert sparse["active"][0] > 0
    for key in ("v_upper", "v_lower", "min_gap"):
        assert np.allclose(sparse[key], dense[key], rtol=1e-12, atol=1e-15), key
    systems = [sparse["system"], dense["system"]]
    assert systems[0].matrix_builds > 1 and systems[1].matrix_builds == 1
    x = systems[0].x.duplicate()
    for sysm in systems:
        sysm.gather(x)
        sysm.residual(None, x, sysm.b.duplicate())
        sysm.jacobian(None, x, sysm.A, sysm.A)
    (pat_s, Js), (pat_d, Jd) = _csr(systems[0].A), _csr(systems[1].A)
    assert len(pat_s) < len(pat_d)
    nz = np.nonzero(Jd)
    assert set(zip(nz[0].tolist(), nz[1].tolist())) <= pat_s
    assert np.abs(Js - Jd).max() <= 1e-14 * np.abs(Jd).max()
    assert sparse["contact"].summary()["active"] > 0


def test_candidates_found_within_a_step_get_the_history_of_its_start():
    """Two flat plates 3 mm apart (5 mm between mid-surfaces, beyond the 2.5 mm candidate
    margin of the first step): no candidates at the start. Moved into contact by hand, the
    slave points join the candidates and get as previous contact point their projection at
    the start -- the material point (X, Y) right below them."""
    h = MAT.thickness
    lower = Plate(rectangle(MPI.COMM_WORLD, 0.5, 0.5, 2, 2), MAT, name="lower")
    upper = Plate(rectangle(MPI.COMM_WORLD, 0.5, 0.5, 2, 2), MAT, name="upper",
                  initial=lambda X: ufl.as_vector([X[0], X[1], h + 3e-3]))
    contact = Contact([lower, upper], [ContactPair("upper", "lower", ContactLaw(EPS, EPS, 0.3))])
    MonolithicSystem([lower.r, upper.r], [lower.elastic_residual(), upper.elastic_residual()],
                     [], global_terms=[contact])
    p = contact._pairs[0]
    assert len(p.cand) == 0 and not np.isfinite(p.committed.loc).any()
    r = upper.r.x.array.reshape(-1, 3)
    r[p.slave.blocks[:, [0, 4, 8, 12]], 2] -= 3.5e-3          # positions only: 0.5 mm deep
    upper.r.x.scatter_forward()
    contact.contribute(jacobian=False)
    assert p.trial.active.all()
    X = p.slave.X0[p.cell_of] + p.quad_points[p.gauss_of] @ p.slave.J.T
    assert np.abs(p.committed.loc - X).max() < 1e-12
    assert np.allclose(-p.trial.g_n, 0.5e-3, rtol=1e-9)


def test_control_net_bounds_the_patch():
    """The Bézier net of a BFS patch evaluates, with Bernstein polynomials, to the same
    surface as the Hermite basis, and its box contains the patch."""
    rng = np.random.default_rng(3)
    q = rng.normal(size=(4, 16, 3))
    net = control_net(q).reshape(4, 4, 4, 3)
    t = rng.random((50, 2))
    bern = [np.array([[comb(3, j) * x**j * (1 - x)**(3 - j) for j in range(4)] for x in t[:, k]])
            for k in range(2)]
    r_bern = np.einsum("pa,pb,nabc->npc", bern[0], bern[1], net)
    r_herm = np.einsum("pi,nic->npc", bfs_basis(t[:, 0], t[:, 1])[0], q)
    assert np.abs(r_bern - r_herm).max() < 1e-12
    lo, hi = net.min(axis=(1, 2)), net.max(axis=(1, 2))
    assert np.all((r_herm >= lo[:, None] - 1e-12) & (r_herm <= hi[:, None] + 1e-12))


def test_far_points_bound_never_claims_a_point_within_the_margin():
    """The quick test that lets the candidate growth skip its box distances: for points at
    a cell box's exact distance d (margin d) it must say 'not all beyond', and for points
    farther than sqrt(3) x the net's radius plus the margin from the net's centroid, 'all
    beyond' (its bound: the box lies in that ball)."""
    rng = np.random.default_rng(7)
    q = rng.normal(size=(6, 16, 3)) * [1.0, 1.0, 0.05]     # flattish cells, random twists
    pts = rng.normal(size=(200, 3)) * 3.0
    d = _STSPair._box_distance(pts, q)
    for p in range(0, 200, 7):
        for k in range(6):
            assert _STSPair._beyond_slack(pts[p:p + 1], q[k:k + 1], d[p, k] * (1 + 1e-12)) <= 0
    net = control_net(q)
    c = net.mean(axis=1)
    rho = np.linalg.norm(net - c[:, None], axis=2).max(axis=1)
    reach = np.linalg.norm(pts[:, None] - c[None], axis=2) - np.sqrt(3.0) * rho[None]
    margin = 0.01
    far = np.all(reach > 1.001 * margin + 1e-6, axis=1)
    assert far.any() and not far.all()
    assert _STSPair._beyond_slack(pts[far], q, margin) > 0
    assert np.all(d[far] > margin) and np.all(reach <= d + 1e-12)


def _skip_claims(p, move, rng, n: int) -> tuple[int, int]:
    """Apply ``n`` random motions ``move(scale)`` around the pair's clearance; for each the
    pair skips, check the claim of the skip: the full geometry finds nothing within the
    margin. (skipped, evaluated) counts."""
    base = p.clearance
    skipped = 0
    for _ in range(n):
        move(rng.uniform(0.2, 3.0) * base.slack)
        config = p.configuration()
        if p._clear(config):
            skipped += 1
            if isinstance(p, _STSPair):
                assert p._beyond_slack(p.slave_points(config[0]), config[1], p.margin) > 0
            else:
                face, dist = p._select_faces(*p._face_coordinates(p._body_points(config)))
                assert not np.any((face >= 0) & (dist <= p.margin))
        p.clearance = base
    return skipped, n - skipped


def test_pairs_clear_of_each_other_skip_the_geometry_only_while_it_finds_nothing():
    """A plate 1 m above another (STS) and a plate ~0.3 m above a rigid box (STRS): an
    evaluation measures the clearance (slack > 0, no contributions). Under random motions of
    the plates' coefficients and of the box's position and Cardan angles, of the size of the
    slack and up to three times it, the pair skips the geometry only where the full geometry
    would find every point beyond the margin; it skips some and evaluates others. Brought
    within the margin, it evaluates in full and finds the contact."""
    rng = np.random.default_rng(11)
    lower = Plate(rectangle(MPI.COMM_WORLD, 0.5, 0.5, 2, 2), MAT, name="lower")
    upper = Plate(rectangle(MPI.COMM_WORLD, 0.5, 0.5, 2, 2), MAT, name="upper",
                  initial=lambda X: ufl.as_vector([X[0], X[1], 1.0]))
    contact = Contact([lower, upper], [ContactPair("upper", "lower", ContactLaw(EPS, EPS, 0.3))])
    MonolithicSystem([lower.r, upper.r], [lower.elastic_residual(), upper.elastic_residual()],
                     [], global_terms=[contact])
    p = contact._pairs[0]
    assert p.clearance is not None and p.clearance.slack > 0
    r0 = upper.r.x.array.copy()

    down = np.zeros(r0.shape)
    down.reshape(-1, 3)[p.slave.blocks[:, [0, 4, 8, 12]], 2] = -1.0    # positions only

    def move_plate(scale):   # at random, or straight down (the bound's worst direction)
        d = rng.normal(size=r0.shape) if rng.random() < 0.5 else down
        upper.r.x.array[:] = r0 + scale * d / np.abs(d).max() / p.basis_bound
    skipped, evaluated = _skip_claims(p, move_plate, rng, 60)
    assert skipped > 5 and evaluated > 5
    upper.r.x.array[:] = r0
    upper.r.x.array.reshape(-1, 3)[p.slave.blocks[:, [0, 4, 8, 12]], 2] = 0.9 * MAT.thickness
    rows, _ = contact.contribute(jacobian=False)
    assert p.clearance is None and p.trial.active.all() and rows

    plate = Plate(rectangle(MPI.COMM_WORLD, 0.5, 0.5, 2, 2), MAT, name="plate",
                  initial=lambda X: ufl.as_vector([X[0] - 0.25, X[1] - 0.25, 0.8]))
    hub = RigidBody("hub", 10.0, [1.0, 2.0, 3.0], angles=(0.05, -0.1, 0.2))
    term = RigidBodyTerm(hub)
    contact = Contact([plate, RigidSurface.box(term, (1.0, 1.0, 0.5))],
                      [ContactPair("plate", "hub", ContactLaw(EPS, EPS, 0.3))])
    MonolithicSystem([plate.r], [plate.elastic_residual()], [], global_terms=[term, contact])
    p = contact._pairs[0]
    assert p.clearance is not None and p.clearance.slack > 0
    q0, b0 = plate.r.x.array.copy(), hub.q.copy()

    down = np.zeros(q0.shape)
    down.reshape(-1, 3)[p.slave.blocks[:, [0, 4, 8, 12]], 2] = -1.0
    up = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])

    def move_both(scale):    # at random, or plate down and box up
        d, e = (rng.normal(size=q0.shape), rng.normal(size=6)) if rng.random() < 0.5 else \
            (down, up)
        plate.r.x.array[:] = q0 + 0.5 * scale * d / np.abs(d).max() / p.basis_bound
        hub.q[:] = b0 + 0.5 * scale * e / (np.linalg.norm(e[:3]) +
                                           np.abs(e[3:]).sum() * p.clearance.arm)
    skipped, evaluated = _skip_claims(p, move_both, rng, 60)
    assert skipped > 5 and evaluated > 5


# -- a plate resting on a rigid plane ----------------------------------------------------
@pytest.mark.parametrize("points", [None, 2, 5])
def test_resting_plate_penetration(points):
    """Static: penetration rho h g / eps_N, normal force = weight, on the Contact's 3 x 3
    points per cell or on a pair's own (the weights of any Gauss rule sum to the area)."""
    h = MAT.thickness
    plate = Plate(rectangle(MPI.COMM_WORLD, 0.5, 0.5, 2, 2), MAT, name="plate",
                  initial=lambda X: ufl.as_vector([X[0], X[1], h / 2]))
    ground = cc.fixed_body("ground")
    contact = Contact([plate, RigidSurface.plane(ground)],
                      [ContactPair("plate", "ground", ContactLaw(EPS, EPS, 0.3), points=points)])
    dr = ufl.TestFunction(plate.V)
    F = plate.elastic_residual() - gravity_work(ufl.as_vector([0, 0, -G]), dr, MAT.rho, h) * plate.dx
    system = MonolithicSystem([plate.r], [F], [], global_terms=[ground, contact])
    rep = NewtonSolver(system, prefix="rftc_rest_").solve()
    assert rep.converged
    contact.update()
    s = contact.summary()
    pen = MAT.rho * h * G / EPS
    assert abs(-s["min_gap"] / pen - 1.0) < 0.01
    assert abs(s["normal_force"][2] / (MAT.rho * h * G * 0.25) - 1.0) < 1e-8
    assert s["active"] == 4 * (points or 3) ** 2
    # the XDMF contact pressure (DG0): the weight per area in every owned cell
    p = contact.pressure("plate").x.array[:plate.mesh.topology.index_map(2).size_local]
    assert np.abs(p / (MAT.rho * h * G) - 1.0).max() < 1e-8
    with pytest.raises(ValueError, match="no plate named"):
        contact.pressure("ground")


def _hinged_on_a_face(points: int, L: float, phi: float) -> dict:
    """One L x L cell whose edge x = 0 lies on the plane z = 0 (a hinge on the face), the
    plate at angle ``phi`` to the face normal: the contact of that state (no solve)."""
    plate = Plate(rectangle(MPI.COMM_WORLD, L, L, 1, 1), MAT, name="plate",
                  initial=lambda X: ufl.as_vector([X[0] * np.sin(phi), X[1], X[0] * np.cos(phi)]))
    ground = cc.fixed_body("ground")
    contact = Contact([plate, RigidSurface.plane(ground)],
                      [ContactPair("plate", "ground", ContactLaw(EPS, EPS, 0.3), points=points)])
    system = MonolithicSystem([plate.r], [plate.elastic_residual()], [],
                              global_terms=[ground, contact])
    system.gather(system.x)
    system.residual(None, system.x, system.b)
    contact.update()
    return contact.summary()


def test_a_plate_folding_onto_a_face_about_a_hinge_on_it():
    """The panel-satellite contact of Sec. 7.2 (docs/deployment.md): a plate hinged on a face
    meets it within (h/2) / cos(phi) of the hinge line, phi its angle to the face normal. With
    that strip 0.08 of the cell, the 3 x 3 Gauss points (the first at 0.113) miss it and the
    5 x 5 points (the first at 0.047) find it, with the force eps_N sum w (h/2 - s cos phi)
    of the points in the strip."""
    L, h = 0.3125, MAT.thickness
    phi = np.arccos(0.5 * h / (0.08 * L))
    assert _hinged_on_a_face(3, L, phi)["active"] == 0
    s = _hinged_on_a_face(5, L, phi)
    x, w = np.polynomial.legendre.leggauss(5)
    t, w = 0.5 * (x + 1.0) * L, 0.5 * w * L                  # 1D points and weights on [0, L]
    depth = 0.5 * h - t * np.cos(phi)
    inside = depth > 0
    assert s["active"] == 5 * int(inside.sum()) == 5
    force = EPS * (w[inside] @ depth[inside]) * L             # the 5 points along the hinge
    assert abs(s["normal_force"][2] / force - 1.0) < 1e-6
    assert abs(-s["min_gap"] / depth.max() - 1.0) < 1e-6


# -- inclined plane: stick and slide ---------------------------------------------------
@pytest.fixture(scope="module")
def sliding():
    return cc.incline(0.5, 0.3, t_end=0.2)


@pytest.fixture(scope="module")
def sticking():
    return cc.incline(0.25, 0.3, t_end=0.3, ramp=0.1)


def test_sliding_acceleration(sliding):
    hist = sliding[0]
    assert hist["status"] == "completed"
    th = hist["theta"]
    ref = G * (np.sin(th) - 0.3 * np.cos(th))
    sel = hist["t"] > 0.1
    a = np.polyfit(hist["t"][sel], hist["v_slope"][sel], 1)[0]
    assert abs(a / ref - 1.0) < 0.01
    assert np.all(hist["slipping"][sel] == 36)


def test_sliding_friction_force(sliding):
    hist = sliding[0]
    sel = hist["t"] > 0.1
    assert np.allclose(hist["tangential"][sel], 0.3 * hist["normal"][sel], rtol=1e-6)
    assert abs(hist["normal"][-1] / (hist["mass"] * G * np.cos(hist["theta"])) - 1) < 0.01


def test_sticking_plate_does_not_slide(sticking):
    hist = sticking[0]
    assert hist["status"] == "completed"
    th = hist["theta"]
    creep = MAT.rho * MAT.thickness * G * np.sin(th) / EPS     # tangential penalty depth
    # quasi-static start (gravity ramped over 0.1 s): the plate creeps by the tangential
    # penalty depth and stays
    assert np.abs(hist["s_slope"]).max() < 1.2 * creep
    assert np.all(hist["slipping"] == 0)
    # after the ramp: no drift (the residual tangential-penalty vibration, |v| ~ 1 mm/s,
    # has zero mean)
    late = hist["t"] > 0.2
    v_free = G * np.sin(th) * hist["t"][-1]                      # frictionless, for scale
    assert abs(hist["v_slope"][late].mean()) < 1e-3 * v_free
    assert np.ptp(hist["s_slope"][late]) < 0.2 * creep


def test_newton_quadratic_in_sliding_step():
    """Sliding with a lateral velocity (the friction direction turns within the step)."""
    opts = {"snes_stol": 0.0, "snes_rtol": 1e-14, "snes_atol": 1e-7, "snes_max_it": 12}
    hist, _, rec = cc.incline(0.5, 0.3, t_end=0.03, lateral_velocity=0.5,
                              newton_options=opts, prefix="rftc_contact_quadratic_")
    assert hist["status"] == "completed"
    assert hist["slipping"][-1] == 36
    r = np.array(rec.reports[-1].residual_norms)
    print("Newton residual norms of the last sliding step:", r)
    assert len(r) >= 3
    # quadratic: log(r_{k+1}/r_0) ~ 2 log(r_k/r_0) while above round-off
    e = r / r[0]
    k = np.nonzero(e > 1e-9)[0]
    rates = [np.log(e[i + 1]) / np.log(e[i]) for i in k[1:] if i + 1 < len(e)]
    assert rates and min(rates) > 1.8, rates


# -- plate dropped on a plate -----------------------------------------------------------
@pytest.fixture(scope="module")
def dropped():
    return cc.drop(t_end=0.04, dt=1e-3)


def test_drop_no_interpenetration_beyond_penalty_depth(dropped):
    assert dropped["status"] == "completed"
    # rigid-plate estimate: 1/2 (m/2) v0^2 = 1/2 eps_N A delta^2
    depth = 0.1 * np.sqrt(MAT.rho * MAT.thickness / (2 * EPS))
    pen = -dropped["min_gap"].min()
    assert pen < 1.02 * depth
    assert pen > 0.9 * depth


def test_drop_momentum_conserved(dropped):
    p = np.array(dropped["p"])
    p0 = -dropped["mass"] * 0.1
    assert np.abs(p[:, 2] - p0).max() < 1e-8 * abs(p0)
    assert np.abs(p[:, :2]).max() < 1e-8 * abs(p0)


def test_drop_velocities_exchanged(dropped):
    """Frictionless elastic impact of equal masses: the velocities swap."""
    assert dropped["active"][-1] == 0
    assert abs(dropped["v_lower"][-1] / -0.1 - 1) < 0.01
    assert abs(dropped["v_upper"][-1]) < 0.01 * 0.1


# -- stick-slip ---------------------------------------------------------------------------
def test_stick_slip_cycle():
    """Plate on a horizontal plane pulled through a spring (k = 200 N/m, distributed over
    the plate) whose end moves at 2 cm/s: the friction force climbs to mu_s N, drops to
    mu_d N while sliding, the plate re-sticks when the spring force is 2 mu_d N - mu_s N
    (harmonic slip phase, symmetric about mu_d N), and the cycle repeats. rho_inf = 0.3 and
    dt = 10 ms damp the stiff tangential-penalty vibration (omega_T dt = 1.4) of the stick
    phases; the load grows by k V dt = 0.75 % of mu_s N per step."""
    mu_s, mu_d, k = 0.4, 0.25, 200.0
    hist, _, _ = cc.incline(0.0, mu_s, mu_d, t_end=2.9, dt=0.01, spring=(k, 0.02),
                            rho_inf=0.3)
    assert hist["status"] == "completed"
    N = hist["mass"] * G
    slip = hist["slipping"] > 0
    onsets = np.nonzero(slip[1:] & ~slip[:-1])[0] + 1
    resticks = np.nonzero(~slip[1:] & slip[:-1])[0] + 1
    assert len(onsets) >= 2, "expected at least two stick->slip transitions"
    assert len(resticks) >= 1
    for i in onsets:   # the last sticking step holds the static friction level
        assert mu_s * N * (1 - 0.01) < hist["tangential"][i - 1] <= mu_s * N * (1 + 1e-9)
    assert np.all(hist["slipping"][slip] == 36)
    assert np.allclose(hist["tangential"][slip], mu_d * N, rtol=1e-6)
    for i in resticks:  # spring force at the last sliding step
        assert abs(hist["spring"][i - 1] / ((2 * mu_d - mu_s) * N) - 1) < 0.02


# -- MPI ------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["incline", "drop"])
def test_mpi_matches_serial(case):
    env = child_env(**MPIRUN_VARS)
    script = str(ROOT / "tests" / "contact_case.py")
    out = {}
    for ranks in (1, 2):
        cmd = [sys.executable, "-m", "mpi4py", script, case]
        if ranks > 1:
            cmd = ["mpirun", "-n", str(ranks), *cmd]
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, proc.stderr[-3000:]
        line = [s for s in proc.stdout.splitlines() if s.startswith("RESULT ")][-1]
        out[ranks] = json.loads(line[7:])
    assert out[1]["status"] == out[2]["status"] == "completed"
    for key, v in out[1].items():
        if isinstance(v, float):
            assert abs(out[2][key] - v) <= 1e-7 * max(abs(v), 1e-12) + 1e-14, key
        else:
            assert out[2][key] == v, key
