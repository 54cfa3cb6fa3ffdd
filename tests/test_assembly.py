"""MonolithicSystem's residual against DOLFINx's block assembly with lifting (issue 14)."""
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.plate import Plate, rectangle

TABLE1 = PlateMaterial(E=1.93e9, nu=0.3, rho=36.8, thickness=0.01, damping=1e-4)


def _clamped_plates(n: int) -> MonolithicSystem:
    """n cantilever plates (clamped at x = 0, line load on x = 1) in one system, each
    unknown moved off its reference configuration by a random field."""
    rng = np.random.default_rng(7)
    plates, residuals, bcs = [], [], []
    for k in range(n):
        p = Plate(rectangle(MPI.COMM_WORLD, 1.0, 0.25, 4, 2), TABLE1, name=f"plate{k}")
        bcs.append(p.fix(p.vertices_where(lambda x: np.isclose(x[0], 0.0))))
        ds = p.edge_measure(lambda x: np.isclose(x[0], 1.0))
        residuals.append(p.elastic_residual() - 3.0 * ufl.TestFunction(p.V)[2] * ds)
        p.r.x.array[:] += 1e-3 * rng.standard_normal(len(p.r.x.array))
        p.r.x.scatter_forward()
        plates.append(p)
    return MonolithicSystem([p.r for p in plates], residuals, bcs)


def _with_lifting(system: MonolithicSystem) -> np.ndarray:
    """F(x) with BC rows x - g, by DOLFINx's block assembly (lifting by x0 = the iterate)."""
    x0 = compat.create_vector_block(system.F)
    system.gather(x0)
    ref = compat.create_vector_block(system.F)
    compat.assemble_vector_block(ref, system.F, system.J, system.bcs, x0=x0, scale=-1.0)
    return ref.getArray(readonly=True).copy()


@pytest.mark.parametrize("fields", [1, 2])
def test_residual_without_lifting_equals_block_assembly_bit_for_bit(fields):
    # on the BCs (as after apply_bcs and through Newton) the lifting A (g - x) adds
    # nothing, so MonolithicSystem skips it: the same residual to the last bit
    system = _clamped_plates(fields)
    system.apply_bcs()
    system.gather(system.x)
    assert system._holds_bcs()
    b = system.b.duplicate()
    system.residual(None, system.x, b)
    ref = _with_lifting(system)
    assert np.linalg.norm(ref) > 1.0
    assert np.array_equal(b.getArray(readonly=True), ref)


def test_residual_off_the_bcs_keeps_the_lifting():
    # a clamped DOF away from g: BC rows x - g != 0, and the lifting moves the free rows
    system = _clamped_plates(2)
    system.apply_bcs()
    u = system.unknowns[1]
    dof = system._field_bcs[1][0].dof_indices()[0][0]
    u.x.array[3 * dof] += 1e-3
    u.x.scatter_forward()
    system.gather(system.x)
    assert not system._holds_bcs()
    b = system.b.duplicate()
    system.residual(None, system.x, b)
    ref = _with_lifting(system)
    assert np.array_equal(b.getArray(readonly=True), ref)
    row = system._sizes[0] + 3 * dof    # the moved DOF's row in the block layout
    assert ref[row] != 0.0


def test_jacobian_blocks_are_those_of_the_unknowns_each_residual_depends_on():
    """The block (i, j) exists where residual i varies with unknown j: not where u_j is
    absent from it, nor where it enters only through a condition (zero derivative)."""
    msh = rectangle(MPI.COMM_WORLD, 1.0, 1.0, 2, 2)
    V = compat.function_space(msh, compat.lagrange_element(msh, 1))
    u = [fem.Function(V) for _ in range(3)]
    v = ufl.TestFunction(V)
    dx = ufl.dx(domain=msh)
    residuals = [
        (u[0] ** 2 + u[1]) * v * dx,                                              # u0, u1
        (u[1] + ufl.conditional(ufl.gt(u[2], 0.0), 1.0, 2.0)) * v * dx,           # u1
        (u[2] + u[0] * u[2]) * v * dx,                                            # u2, u0
    ]
    system = MonolithicSystem(u, residuals)
    present = [[block is not None for block in row] for row in system.J]
    assert present == [[True, True, False], [False, True, False], [True, False, True]]
