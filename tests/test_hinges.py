"""Hinges, torsional springs, guide wires and prescribed motion (rftc_fem/hinges.py,
rftc_fem/nodal_energy.py)."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from conftest import MPIRUN_VARS
from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.elements import hermite_interpolate
from rftc_fem.hinges import FixedPoint, GuideWire, Hinge, PrescribedDisplacement
from rftc_fem.joints import Clamp, RigidBodyTerm
from rftc_fem.rigid import RigidBody
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.newton import NewtonSolver
from rftc_fem.nodal_energy import EdgeMoment, TorsionalSpring
from rftc_fem.plate import Plate, rectangle
from rftc_fem.probes import PlateProbes
from rftc_fem.script_runs import child_env
from rftc_fem.simulation import Simulation, solve_static

MAT = PlateMaterial(E=1e9, nu=0.3, rho=10.0, thickness=0.01)


def at(x0):
    return lambda x: np.isclose(x[0], x0)


def strip(nx=2, ny=1, comm=MPI.COMM_WORLD):
    """Panel A on [0,1]^2 and panel B on [1,2]x[0,1] (its own mesh), flat, hinged at x = 1."""
    a = Plate(rectangle(comm, 1.0, 1.0, nx, ny), MAT, name="A")
    b = Plate(rectangle(comm, 1.0, 1.0, nx, ny), MAT, name="B",
              initial=lambda X: ufl.as_vector([1.0 + X[0], X[1], 0.0]))
    hinge = Hinge(a, 0, at(1.0), b, 1, at(0.0))
    fix_a = a.fix(a.vertices_where(lambda x: np.full(x.shape[1], True)))
    return a, b, hinge, fix_a


def rigid_fold(beta):
    """Panel B rotated rigidly by beta about the hinge line x = 1, z = 0 (exact bicubic map)."""
    return lambda X: ufl.as_vector([1.0 + X[0] * np.cos(beta), X[1], X[0] * np.sin(beta)])


@pytest.mark.parametrize("beta", [0.5, np.pi / 2, 2.5])
def test_hinge_folds_freely(beta):
    """The far edge of B turned by beta: B follows as a rigid body (no moment resistance)."""
    a, b, hinge, fix_a = strip()
    g = fem.Function(b.V)
    far = b.vertices_where(at(1.0))
    bc_b = b.fix(far, values=g)
    F = [a.elastic_residual(), b.elastic_residual()]
    system = MonolithicSystem([a.r, b.r], F, [fix_a, bc_b], global_terms=[hinge])

    def load(s):
        hermite_interpolate(g, b.frame, rigid_fold(s * beta))
        system.apply_bcs()

    stats = solve_static(NewtonSolver(system, prefix="rftc_hinge_fold_"), load, steps=8)
    assert stats.status == "completed"
    exact = fem.Function(b.V)
    hermite_interpolate(exact, b.frame, rigid_fold(beta))
    err = MPI.COMM_WORLD.allreduce(np.abs(b.r.x.array - exact.x.array).max(), op=MPI.MAX)
    assert err < 1e-8
    assert hinge.max_violation() < 1e-8
    energy = compat.assemble_scalar(compat.form(b.strain_energy()))
    assert abs(energy) < 1e-10
    # hinge reactions vanish to round-off of the E h-sized residual rows: the hinge is free
    assert np.abs(hinge.lam).max() < 1e-10


def spring_case(k=100.0, M=50.0, nx=2, ny=1, steps=5):
    """A fixed, B loaded by an end moment M about y, torsional spring k: (fold angle change,
    max hinge residual, z of B's far corner)."""
    a, b, hinge, _ = strip(nx, ny)
    # A held by a Clamp of all its nodes to a fixed body, not by Dirichlet rows: with 0.5.2,
    # MonolithicSystem's BC rows plus global terms fail in parallel (see docs/deployment.md)
    ground = RigidBodyTerm(RigidBody("ground", 1.0, [1.0, 1.0, 1.0]))
    for c in range(6):
        ground.body.prescribe(c, lambda t: 0.0)
    hold = Clamp(a, 0, a.vertices_where(lambda x: np.full(x.shape[1], True)), ground)
    spring = TorsionalSpring(hinge, k)
    moment = EdgeMoment(b, 1, at(1.0), 0.0, axis=(0.0, 1.0, 0.0))
    system = MonolithicSystem([a.r, b.r], [a.elastic_residual(), b.elastic_residual()],
                              [], global_terms=[ground, hold, hinge, spring, moment])
    phi0 = spring.fold_angles().copy()

    def load(s):
        moment.moment = s * M

    stats = solve_static(NewtonSolver(system, prefix="rftc_hinge_spring_"), load, steps=steps)
    dphi = spring.fold_angles() - phi0
    zc = PlateProbes(b.mesh, {"C": (1.0, 0.0)}, {"z": b.r[2]}).values()
    zc = MPI.COMM_WORLD.bcast(None if zc is None else float(zc[0]), root=0)
    return {"status": stats.status, "dphi": float(spring.weights @ dphi),
            "dphi_spread": float(np.ptp(dphi)), "residual": hinge.max_violation(), "z": zc}


def test_torsional_spring_turns_by_moment_over_stiffness():
    k, M = 100.0, 50.0
    r = spring_case(k, M)
    assert r["status"] == "completed"
    assert abs(r["dphi"] - M / k) < 1e-6
    assert r["residual"] < 1e-8
    assert r["z"] < -0.3  # B turned about +y (tip down) and bent, a large rotation


def test_hinge_refuses_mismatched_edges():
    a = Plate(rectangle(MPI.COMM_WORLD, 1.0, 1.0, 2, 1), MAT, name="A")
    b = Plate(rectangle(MPI.COMM_WORLD, 1.0, 1.0, 2, 1), MAT, name="B",
              initial=lambda X: ufl.as_vector([1.5 + X[0], X[1], 0.0]))
    with pytest.raises(ValueError, match="no node"):
        Hinge(a, 0, at(1.0), b, 1, at(0.0))


def test_point_driven_along_a_wire_follows_the_drive():
    """Cantilever whose tip corner is driven along an inclined wire by d(t)."""
    plate = Plate(rectangle(MPI.COMM_WORLD, 1.0, 0.5, 4, 2), MAT)
    root = plate.fix(plate.vertices_where(at(0.0)))
    e = np.array([0.3, 0.0, 1.0]) / np.hypot(0.3, 1.0)
    p0 = np.array([1.0, 0.5, 0.0])

    def d(t):
        return 0.05 * (1.0 - np.cos(np.pi * t))

    wire = GuideWire(plate, 0, (1.0, 0.5), p0, e)
    drive = PrescribedDisplacement(plate, 0, (1.0, 0.5), d, direction=e, origin=p0)
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(0.6))
    F = plate.dynamic_residual(alpha.acceleration, alpha.velocity)
    system = MonolithicSystem([plate.r], [F], [root], global_terms=[wire, drive])
    probe = PlateProbes(plate.mesh, {"D": (1.0, 0.5)},
                        {c: plate.r[i] for i, c in enumerate("xyz")})
    errors = []

    def after(t):
        v = probe.values()
        v = MPI.COMM_WORLD.bcast(v, root=0)
        rel = v - p0
        errors.append((abs(rel @ e - d(t)), np.linalg.norm(rel - (rel @ e) * e)))

    sim = Simulation(system, [alpha], before_step=drive.set_time, after_step=after,
                     prefix="rftc_wire_")
    stats = sim.run(0.0, 0.5, 0.025)
    assert stats.status == "completed"
    along = max(x[0] for x in errors)
    off = max(x[1] for x in errors)
    assert along < 1e-8
    assert off < 1e-8
    assert drive.max_violation() < 1e-8
    assert d(0.5) == pytest.approx(0.05)


@pytest.mark.mpi
def test_spring_hinge_serial_and_two_ranks_agree(tmp_path):
    root = Path(__file__).resolve().parents[1]
    env = child_env([root / "tests"], **MPIRUN_VARS)
    out = {}
    for ranks in (1, 2):
        path = tmp_path / f"r{ranks}.json"
        cmd = [sys.executable, "-m", "mpi4py", str(Path(__file__)), str(path)]
        if ranks > 1:
            cmd = ["mpirun", "-n", str(ranks), *cmd]
        proc = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr
        out[ranks] = json.loads(path.read_text())
    assert out[1]["status"] == out[2]["status"] == "completed"
    assert abs(out[2]["dphi"] - out[1]["dphi"]) < 1e-10
    assert abs(out[2]["z"] - out[1]["z"]) < 1e-10 * abs(out[1]["z"])


if __name__ == "__main__":  # the MPI comparison runs this file as a script
    result = spring_case(nx=4, ny=2)
    if MPI.COMM_WORLD.rank == 0:
        Path(sys.argv[1]).write_text(json.dumps(result))


def test_fixed_points_prop_a_cantilever():
    """Propped cantilever: root clamped, both tip corners held by FixedPoint (3 multiplier
    rows each) under a uniform load q. The same props as a Dirichlet condition on the corners'
    positions give the same state, and the multipliers equal the reactions read off the
    unconstrained residual there; the props carry about the beam's 3/8 q L b (point props at
    the corners let the tip edge sag a little between them)."""
    L, b, q = 1.0, 0.2, 50.0
    mat = PlateMaterial(E=1e9, nu=0.0, rho=1.0, thickness=0.01)

    def solve(with_multipliers: bool):
        plate = Plate(rectangle(MPI.COMM_WORLD, L, b, 4, 1), mat, linear=True)
        bcs = [plate.fix(plate.vertices_where(at(0.0)))]
        props = []
        if with_multipliers:
            props = [FixedPoint(plate, 0, (L, y), (L, y, 0.0), name=f"prop{k}")
                     for k, y in enumerate((0.0, b))]
        else:
            bcs.append(plate.fix(plate.vertices_where(at(L)), slots=("r",)))
        F = plate.elastic_residual() - q * ufl.TestFunction(plate.V)[2] * plate.dx
        system = MonolithicSystem([plate.r], [F], bcs, global_terms=props)
        assert NewtonSolver(system, prefix="rftc_prop_").solve().converged
        return plate, props, F

    plate, props, _ = solve(True)
    ref, _, F_ref = solve(False)
    assert np.abs(plate.r.x.array - ref.r.x.array).max() < 1e-10
    reaction = sum(p.scale * p.values()[2] for p in props)   # F + s C^T lam = 0
    R = compat.assemble_vector(compat.form(F_ref))
    R.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    tip = ref.dofs(ref.vertices_where(at(L)), ("r",))
    n_own = ref.V.dofmap.index_map.size_local
    local = -R.getArray()[3 * tip[tip < n_own] + 2].sum()   # support force = -F there
    assert MPI.COMM_WORLD.allreduce(local, op=MPI.SUM) == pytest.approx(reaction, rel=1e-8)
    assert reaction == pytest.approx(3.0 / 8.0 * q * L * b, rel=2e-3)
    assert max(p.max_violation() for p in props) < 1e-12
    with pytest.raises(ValueError, match="3 numbers"):
        FixedPoint(plate, 0, (L, 0.0), (L, 0.0))
