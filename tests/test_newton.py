"""Newton strategy, Jacobian assembly of the global terms, and material parameters as
fem.Constants (issue 14; issue 12 section 4)."""
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from forms import plate as plate_forms
from forms.heat import ThermalMaterial
from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.newton import DEFAULT_OPTIONS, NewtonSolver
from rftc_fem.plate import Plate, rectangle
from rftc_fem.spacecraft import satellite
from rftc_fem.thermal import HeatModel, Sun, ThermalPlate

TABLE1 = PlateMaterial(E=1.93e9, nu=0.3, rho=36.8, thickness=0.01, damping=1e-4)
HEAT = ThermalMaterial(1.5, 921.0, 0.79, 0.79, 0.7, 0.7, 273.0)


def _satellite(prescribed: bool, **newton):
    motion = (lambda t: (np.zeros(3), np.array([0.0, 0.02 * t**2, 0.0]))) if prescribed else None
    sat = satellite(MPI.COMM_WORLD, TABLE1, HeatModel("rfc", HEAT, Sun(0.0)), 4.0, 1.0, 2, 1,
                    prescribed_motion=motion)
    for key, value in newton.items():
        setattr(sat.simulation.newton, key, value)
    return sat


@pytest.mark.parametrize("prescribed", [False, True])
def test_bordered_jacobian_matches_finite_differences(prescribed):
    """The assembled Jacobian (plate kernels + rigid-body complex steps on the free
    coordinates + the clamp's batched entries) times a direction equals the central
    difference of the residual, on every row that is not held (prescribed rows are the
    identity); the hub is free, or fully prescribed (then it adds no rows of its own)."""
    sat = _satellite(prescribed)
    sim, system = sat.simulation, sat.simulation.system
    sim.run(0.0, 0.2, 0.1)  # a moving, deformed state with non-zero multipliers
    system.gather(system.x)
    x = system.x.copy()
    system.jacobian(None, x, system.A, system.A)
    held = system._prescribed_rows()
    rng = np.random.default_rng(7)
    v = x.duplicate()
    v.setArray(rng.standard_normal(x.getLocalSize()) * (1e-3 + np.abs(x.getArray())))
    r0 = v.getOwnershipRange()[0]
    v.getArray()[held - r0] = 0.0
    Jv = system.A.createVecLeft()
    system.A.mult(v, Jv)
    eps = 1e-6
    fp, fm = system.b.duplicate(), system.b.duplicate()
    for sign, out in ((1.0, fp), (-1.0, fm)):
        xs = x.copy()
        xs.axpy(sign * eps, v)
        system.residual(None, xs, system.b)
        system.b.copy(out)
    fd = (fp.getArray() - fm.getArray()) / (2 * eps)
    keep = np.setdiff1d(np.arange(len(fd)), held - r0)
    err = np.abs(fd[keep] - Jv.getArray()[keep]).max()
    assert err <= 1e-6 * np.abs(Jv.getArray()[keep]).max()
    if prescribed:
        rows, blocks = sat.parts.hub_term.contribute(jacobian=True)
        assert rows == [] and blocks == []


def test_modified_newton_matches_full_newton_at_tight_tolerance():
    """Modified Newton (kept Jacobians, floor criterion) and full Newton converged far
    below the floor's scale (stol 1e-13, no floor test) reach the same states: the
    difference is within the attainable accuracy ||J^-1|| eps |J||x| -- bounded here by
    1e-9 of the state -- while the modified run assembles fewer Jacobians than it iterates."""
    def run(stol=None, **newton):
        sat = _satellite(False, **newton)
        sim = sat.simulation
        if stol is not None:
            sim.newton.snes.setTolerances(stol=stol)
        sim.run(0.0, 0.6, 0.05)
        system = sim.system
        system.gather(system.x)
        return system.x.getArray().copy(), sim.newton, sim.stats

    x_full, n_full, st_full = run(stol=1e-13, jacobian_reuse="no", floor_factor=0.0)
    x_mod, n_mod, st_mod = run()
    assert st_full.status == st_mod.status == "completed"
    assert n_mod.total_jacobians < n_mod.total_iterations
    assert n_full.total_jacobians == n_full.total_iterations
    assert np.abs(x_mod - x_full).max() <= 1e-9 * np.abs(x_full).max()


def test_step_reuse_refreshes_at_each_step_and_matches_full_newton():
    """``jacobian_reuse = "step"``: every step's solve assembles at its first iteration, later
    iterations keep that factorization (fewer Jacobians than iterations), and the states
    reach those of full Newton converged far below the floor (stol 1e-13) within the
    attainable accuracy, bounded here by 1e-9 of the state."""
    def run(stol=None, **newton):
        sat = _satellite(True, **newton)
        sim, system = sat.simulation, sat.simulation.system
        if stol is not None:
            sim.newton.snes.setTolerances(stol=stol)
        starts = []
        jacobian = system.jacobian

        def spy(snes, *a):
            starts.append(snes.getIterationNumber() == 0)
            jacobian(snes, *a)

        system.jacobian = spy
        sim.run(0.0, 0.6, 0.05)
        system.gather(system.x)
        return system.x.getArray().copy(), sim.newton, sum(starts)

    x_full, _, _ = run(stol=1e-13, jacobian_reuse="no", floor_factor=0.0)
    x_step, n_step, at_start = run(jacobian_reuse="step")
    assert at_start == 12                          # 0.6 s / 0.05 s: one per step
    assert n_step.total_jacobians < n_step.total_iterations
    assert np.abs(x_step - x_full).max() <= 1e-9 * np.abs(x_full).max()


def test_request_refresh_assembles_the_next_iteration():
    """A new solve starts with the kept factorization (no assembly at iteration 0) unless a
    refresh was requested; then iteration 0 assembles."""
    sat = _satellite(False)
    sim = sat.simulation
    sim.run(0.0, 0.2, 0.05)
    newton, system = sim.newton, sim.system
    assembled = []
    jacobian = system.jacobian

    def spy(snes, *a):
        assembled.append(snes.getIterationNumber())
        jacobian(snes, *a)

    system.jacobian = spy
    for refresh in (False, True):
        for it in sim.integrators:
            it.prepare(0.05)
        sat.parts.hub.set_time(0.25)
        assembled.clear()
        if refresh:
            newton.request_refresh()
        assert newton.solve().converged
        assert (0 in assembled) == refresh
        for it in sim.integrators:
            it.restore()


def _elastic_residual(plate, E):
    """Assembled elastic residual with E as a literal (the compiled-in version)."""
    m = plate.material
    eps0, kappa = plate.strains()
    W = plate_forms.strain_energy_density(eps0, kappa, E, m.nu, m.thickness)
    F = ufl.derivative(W * plate.dx, plate.r, ufl.TestFunction(plate.V))
    return compat.assemble_vector(compat.form(F)).getArray().copy()


def test_material_parameters_compile_once_and_equal_literals():
    """Two Young's moduli give the same form signature (one kernel for a sweep); the
    residual scales with E exactly as the energy does (W linear in E), and equals the
    residual with E compiled in as a literal to round-off."""
    msh = rectangle(MPI.COMM_WORLD, 1.0, 0.5, 2, 1)
    plates = []
    for i, E in enumerate((1e9, 3e9)):
        p = Plate(msh, PlateMaterial(E=E, nu=0.3, rho=1.0, thickness=0.01), name=f"p{i}")
        p.r.x.array[:] += 1e-3 * np.sin(np.arange(len(p.r.x.array)))  # a strained state
        plates.append(p)
    forms = [p.elastic_residual() for p in plates]
    assert forms[0].signature() == forms[1].signature()
    for p in plates:
        p.r.x.array[:] = plates[0].r.x.array
    F1, F3 = (compat.assemble_vector(compat.form(f)).getArray().copy() for f in forms)
    scale = np.abs(F1).max()
    assert np.abs(F3 - 3.0 * F1).max() <= 1e-12 * 3.0 * scale
    assert np.abs(F1 - _elastic_residual(plates[0], 1e9)).max() <= 1e-12 * scale


def test_thermal_parameters_compile_once():
    """The heat residual's signature does not depend on c, kbar, alpha_m, zeta, S0 or alpha0.

    UFL orders the operands of a product of two Constants by their repr, in which the count
    is a decimal string ("...9)" sorts after "...10)"), so two otherwise equal forms whose
    Constants straddle a power of ten differ in signature (one more kernel compiled). The
    forms compared here are built with all Constant counts in one decade."""
    msh = rectangle(MPI.COMM_WORLD, 1.0, 0.5, 2, 1)
    while fem.Constant(msh, 0.0).count() < 1000:
        pass
    sigs = set()
    for c, k, a, angle in ((921.0, 1.5, 0.79, 0.3), (460.5, 3.0, 0.5, 0.9)):
        plate = Plate(msh, TABLE1)
        mat = ThermalMaterial(k, c, a, a, 0.7, 0.7, 273.0)
        for model in ("rftc", "rfct"):
            heat = ThermalPlate(plate, mat, model=model, sun=Sun(1000.0 * c / 921.0, angle))
            sigs.add((model, heat.residual().signature()))
    assert len(sigs) == 2


def test_check_reuse_takes_the_modes_bools_and_01_and_refuses_the_rest():
    """-rftc_jacobian_reuse: a mode's name in any case, a bool or 0/1 (no/yes); anything
    else is a ValueError naming the option's values."""
    from rftc_fem.newton import check_reuse
    assert [check_reuse(v) for v in ("no", "STEP", " yes ", True, False, 0, 1, np.int64(1),
                                     "0", "true", "False")] == \
        ["no", "step", "yes", "yes", "no", "no", "yes", "yes", "no", "yes", "no"]
    for bad in (2, "maybe", ""):
        with pytest.raises(ValueError, match="no|step|yes"):
            check_reuse(bad)


def test_kernels_keep_nan_so_a_diverging_iterate_is_seen():
    """The kernels' C flags reassociate sums but keep IEEE NaN and infinity (no
    -ffinite-math-only): a NaN or an overflow in one node's position reaches the residual
    of exactly the cells around it, which is how Newton tells a diverging iterate
    (rftc_fem/newton.py checks the norm with isfinite)."""
    flags = compat.jit_compile_args()
    assert not {"-ffast-math", "-ffinite-math-only"} & set(flags)
    msh = rectangle(MPI.COMM_WORLD, 1.0, 0.5, 2, 1)
    p = Plate(msh, TABLE1, name="nan")
    form = compat.form(p.elastic_residual())
    clean = compat.assemble_vector(form).getArray().copy()
    assert np.all(np.isfinite(clean))
    def entries(marker):   # the residual entries of the vertices where marker holds
        return (3 * p.dofs(p.vertices_where(marker))[:, None] + np.arange(3)).ravel()
    near = entries(lambda x: np.isclose(x[0], 0.0) & np.isclose(x[1], 0.0))
    far = entries(lambda x: np.isclose(x[0], 1.0))                  # not in the corner's cell
    for bad in (np.nan, np.inf):
        p.r.x.array[:] = p.R.x.array
        p.r.x.array[near[:1]] = bad
        F = compat.assemble_vector(form).getArray()
        assert not np.any(np.isfinite(F[near])), bad
        assert np.array_equal(F[far], clean[far]), bad


def _cantilever_step() -> tuple[Plate, MonolithicSystem, GeneralizedAlpha]:
    """One generalized-alpha step of a clamped 4 x 1 strip released from a perturbed state
    (the clamp restored by the solve): a system of fields only (no global unknowns)."""
    p = Plate(rectangle(MPI.COMM_WORLD, 1.0, 0.25, 4, 1), TABLE1)
    bcs = [p.fix(p.vertices_where(lambda x: np.isclose(x[0], 0.0)))]
    p.r.x.array[:] += 1e-3 * np.random.default_rng(3).standard_normal(len(p.r.x.array))
    p.r.x.scatter_forward()
    al = GeneralizedAlpha(p.r, AlphaParameters(0.9))
    system = MonolithicSystem([p.r], [p.dynamic_residual(al.acceleration, al.velocity)], bcs)
    return p, system, al


@pytest.mark.parametrize("reuse, serial_package", [("yes", "petsc"), ("step", "mumps"),
                                                   ("no", "mumps")])
def test_lu_package_is_chosen_per_system_and_gives_the_same_step(reuse, serial_package):
    """PETSc's own LU for a serial system without global unknowns whose Jacobian is kept
    across steps, MUMPS otherwise (and for systems with multipliers, where PETSc's LU meets
    zero diagonals); the command line's choice wins and is not passed on to the next
    solver. Either package gives the step to the attainable accuracy (1e-9 of the state)."""
    states = {}
    for forced in (None, "mumps", "petsc"):
        p, system, al = _cantilever_step()
        opts = PETSc.Options()
        if forced:
            opts["rftc_lu_test_pc_factor_mat_solver_type"] = forced
        try:
            newton = NewtonSolver(system, prefix="rftc_lu_test_", jacobian_reuse=reuse)
        finally:
            opts.delValue("rftc_lu_test_pc_factor_mat_solver_type")
        expected = forced or _expected_package(serial_package)
        assert newton.lu_package == expected
        assert newton.snes.getKSP().getPC().getFactorSolverType() == expected
        al.prepare(1e-3)
        assert newton.solve().converged
        states[forced] = p.r.x.array.copy()
    ref = states["mumps"]
    for forced in (None, "petsc"):
        assert np.abs(states[forced] - ref).max() <= 1e-9 * np.abs(ref).max()
    # a solver's own choice stays its own: the next one on the prefix, a hub with joints
    # (multipliers), still gets MUMPS
    assert NewtonSolver(_cantilever_step()[1], prefix="rftc_", jacobian_reuse=reuse) \
        .lu_package == _expected_package(serial_package)
    assert _satellite(False, jacobian_reuse="yes").simulation.newton.lu_package == "mumps"


def _expected_package(serial_package: str) -> str:
    return serial_package if MPI.COMM_WORLD.size == 1 else "mumps"


def test_default_lu_is_the_named_package_bit_for_bit():
    """The package a solver picks is in the options while its KSP reads them, so the
    factorization is that of naming it on the command line -- the ordering included (a
    package set afterwards gets PETSc's nested dissection, and other round-off)."""
    def run(named: bool) -> np.ndarray:
        opts = PETSc.Options()
        if named:
            opts["rftc_pc_factor_mat_solver_type"] = "mumps"
        try:
            sim = _satellite(False).simulation
        finally:
            opts.delValue("rftc_pc_factor_mat_solver_type")
        assert sim.newton.lu_package == "mumps"
        sim.run(0.0, 0.3, 0.05)
        sim.system.gather(sim.system.x)
        return sim.system.x.getArray().copy()

    assert np.array_equal(run(False), run(True))


def test_mumps_without_scaling_gives_the_scaled_steps():
    """MUMPS factorizes without its row and column scaling (DEFAULT_OPTIONS: a quarter to a
    third of a factorization of these matrices). On the satellite with joints (multipliers: a saddle
    point, the case scaling is for) the free hub's run takes the same Newton iterations and
    ends within 1e-9 of the state of MUMPS's default scaling (77), six steps in."""
    assert DEFAULT_OPTIONS["mat_mumps_icntl_8"] == 0

    def run(scaling: int | None) -> tuple[np.ndarray, int, int]:
        opts = PETSc.Options()
        if scaling is not None:
            opts["rftc_mat_mumps_icntl_8"] = scaling
        try:
            sim = _satellite(False).simulation
            assert sim.newton.lu_package == "mumps"
            sim.run(0.0, 0.3, 0.05)
        finally:
            if scaling is not None:
                opts.delValue("rftc_mat_mumps_icntl_8")
        sim.system.gather(sim.system.x)
        used = sim.newton.snes.getKSP().getPC().getFactorMatrix().getMumpsInfog(33)
        return sim.system.x.getArray().copy(), sim.newton.total_iterations, used

    (x0, its0, used0), (x77, its77, used77) = run(None), run(77)
    assert (used0, used77) == (0, 7)   # INFOG(33): the scaling used (77 chooses 7 here)
    assert its0 == its77
    assert np.abs(x0 - x77).max() <= 1e-9 * np.abs(x77).max()
