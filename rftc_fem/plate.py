"""A flexible ANCF thin plate: mesh, position space, reference configuration, strains, BCs.

The plate's material coordinates (x, y) are those of its flat, unstressed mid-surface mesh;
its configuration r(x, y) is the BFS^3 field of Eq. (1)-(2).
"""
from __future__ import annotations

import dataclasses
from types import SimpleNamespace
from typing import Callable, Sequence

import numpy as np
import ufl
from dolfinx import fem, mesh as dmesh
from mpi4py import MPI
from petsc4py import PETSc

from forms import plate as plate_forms
from forms.plate import PlateMaterial
from meshes import PanelMesh

from . import compat
from .elements import hermite_interpolate, position_space, vertex_dofs, vertex_coordinates

ANCF_SLOTS = ("r", "r_x", "r_y", "r_xy")
DEFAULT_QUADRATURE = 6  # 4x4 Gauss points: exact for the linear plate's stiffness and mass
MEMBRANE_RULES = ("full", "reduced")
REDUCED_MEMBRANE_DEGREE = 3  # 2x2 Gauss points for the normal membrane strains


def flat(X):
    """The identity map of the x-y plane into 3D: a flat plate at z = 0."""
    return ufl.as_vector([X[0], X[1], 0.0])


def rectangle(comm: MPI.Comm, length: float, width: float, nx: int, ny: int,
              origin: Sequence[float] = (0.0, 0.0)) -> dmesh.Mesh:
    """Structured quadrilateral mesh of [0, length] x [0, width] (material coordinates)."""
    for name, v in (("length", length), ("width", width)):
        if not v > 0:
            raise ValueError(f"plate {name} must be positive, got {v!r}")
    for name, n in (("nx", nx), ("ny", ny)):
        if int(n) != n or n < 1:
            raise ValueError(f"{name} must be a positive integer, got {n!r}")
    p0 = np.array(origin, dtype=float)
    return dmesh.create_rectangle(comm, [p0, p0 + [length, width]], [int(nx), int(ny)],
                                  dmesh.CellType.quadrilateral)


def panel_mesh(comm: MPI.Comm, panel: PanelMesh) -> dmesh.Mesh:
    """The DOLFINx mesh of a checked ``meshes.PanelMesh`` (e.g. a user's mesh read with
    ``meshes.read``): rank 0 gives the cells, DOLFINx partitions them."""
    root = comm.rank == 0
    return compat.create_quadrilateral_mesh(comm, panel.cells if root else np.zeros((0, 4)),
                                            panel.points if root else np.zeros((0, 2)))
def material_constants(msh: dmesh.Mesh, material) -> SimpleNamespace:
    """A ``fem.Constant`` on ``msh`` per (float) field of a material dataclass, same names."""
    return SimpleNamespace(**{f.name: fem.Constant(msh, float(getattr(material, f.name)))
                              for f in dataclasses.fields(material)})


class Plate:
    """An ANCF plate body.

    ``initial`` maps material coordinates X (UFL) to the initial 3D configuration; the plate
    is stress free when flat and unstretched (Eq. 6). ``linear`` selects the small-deformation
    model linearised about the initial configuration (the paper's "linear model").

    ``membrane="reduced"`` integrates the energy of the normal membrane strains (eps0_xx,
    eps0_yy) at 2x2 Gauss points, the shear strain and the bending at ``quadrature_degree``
    (selective integration; docs/model.md, "Quadrature"). It removes the membrane locking
    of coarse meshes in bending, but leaves two zero-energy modes where no slope is held
    (positions zero at every node, uniform in-plane slopes): use it where an edge is
    clamped.
    """

    def __init__(self, msh: dmesh.Mesh, material: PlateMaterial, name: str = "plate",
                 initial: Callable | None = None, linear: bool = False,
                 quadrature_degree: int = DEFAULT_QUADRATURE, membrane: str = "full") -> None:
        if quadrature_degree < 2:
            raise ValueError(f"quadrature_degree must be >= 2, got {quadrature_degree!r}")
        if membrane not in MEMBRANE_RULES:
            raise ValueError(f"membrane integration must be one of {MEMBRANE_RULES}, "
                             f"got {membrane!r}")
        self.membrane = membrane
        self.mesh = msh
        self.material = material
        self.name = name
        self.linear = bool(linear)
        self.V, self.frame = position_space(msh)
        self.r = fem.Function(self.V, name=f"{name}_r")
        self.R = fem.Function(self.V, name=f"{name}_R")
        hermite_interpolate(self.R, self.frame, initial or flat)
        self.r.x.array[:] = self.R.x.array
        self.dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": quadrature_degree})
        # the material's values as fem.Constants: the kernels do not depend on them, so a
        # parameter sweep compiles once (the dataclass keeps the floats for everything else)
        self.c = material_constants(msh, material)
        c = self.c
        self.alpha = ufl.as_vector([c.alpha_x, c.alpha_y, 0.0])
        self.T0 = None  # temperature fields (UFL), set by a thermal model (Eq. 9)
        self.T1 = None

    # -- kinematics ---------------------------------------------------------------------
    def strains(self, r=None):
        """(eps0, kappa) of configuration r (default: the unknown), Eq. (6) or linearised."""
        r = self.r if r is None else r
        if self.linear:
            return plate_forms.linear_strains(r - self.R, self.R)
        return plate_forms.membrane_strain(r), plate_forms.curvature(r)

    def strain_energy_density(self, r=None, T0=None, T1=None):
        """Energy per unit area W(r, T0, T1) (Eqs. 4, 10)."""
        eps0, kappa = self.strains(r)
        m = self.c
        return plate_forms.strain_energy_density(eps0, kappa, m.E, m.nu, m.thickness,
                                                 self.alpha, T0, T1)

    def strain_energy(self) -> ufl.Form:
        """U = int W dA with the plate's temperatures (functional); with the reduced
        membrane rule the normal membrane strains' part is integrated at 2x2 points."""
        if self.membrane == "full":
            return self.strain_energy_density(self.r, self.T0, self.T1) * self.dx
        eps0, kappa = self.strains(self.r)
        m = self.c
        W_n, W_s, W_b = plate_forms.strain_energy_terms(eps0, kappa, m.E, m.nu, m.thickness,
                                                        self.alpha, self.T0, self.T1)
        dx_n = ufl.Measure("dx", domain=self.mesh,
                           metadata={"quadrature_degree": REDUCED_MEMBRANE_DEGREE})
        return W_n * dx_n + (W_s + W_b) * self.dx

    def elastic_residual(self) -> ufl.Form:
        """delta q^T Q_e (Eqs. 15-16) as the derivative of the strain energy."""
        return ufl.derivative(self.strain_energy(), self.r, ufl.TestFunction(self.V))

    def dynamic_residual(self, acceleration, velocity, gravity=None) -> ufl.Form:
        """delta q^T (M qdd + C qd + Q_e - Q_g) of Eq. (17), C = mu M."""
        m = self.c
        dr = ufl.TestFunction(self.V)
        F = plate_forms.inertia_residual(acceleration, velocity, dr, m.rho, m.thickness,
                                         m.damping) * self.dx + self.elastic_residual()
        if gravity is not None:
            F -= plate_forms.gravity_work(gravity, dr, m.rho, m.thickness) * self.dx
        return F

    def initial_acceleration(self, bcs: Sequence[fem.DirichletBC], gravity=None,
                             velocity: fem.Function | None = None) -> np.ndarray:
        """Consistent qdd_0 from M qdd_0 = Q_g - Q_e(q_0) - C qd_0 (Eq. 17), zero on ``bcs``."""
        m = self.c
        u, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)
        zero = ufl.as_vector([0.0, 0.0, 0.0])
        rhs_form = -self.dynamic_residual(zero, zero if velocity is None else velocity, gravity)
        M = compat.assemble_matrix(compat.form(m.rho * m.thickness * ufl.dot(u, v) * self.dx),
                                   list(bcs))
        rhs = compat.assemble_vector(compat.form(rhs_form))
        compat.set_bc(rhs.array_w, list(bcs), compat.petsc_vec(self.r).array_r, 0.0)
        ksp = PETSc.KSP().create(M.getComm())
        ksp.setOperators(M)
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        ksp.getPC().setFactorSolverType("mumps")
        acc = fem.Function(self.V)
        ksp.solve(rhs, compat.petsc_vec(acc))
        acc.x.scatter_forward()
        ksp.destroy()
        M.destroy()
        return acc.x.array.copy()

    def momentum_forms(self, velocity) -> tuple[list[ufl.Form], list[ufl.Form]]:
        """Functionals of the linear momentum int rho h v and the angular momentum about the
        origin int rho h r x v (3 components each)."""
        m = self.c
        mu = m.rho * m.thickness
        lin = [mu * velocity[i] * self.dx for i in range(3)]
        ang = [mu * ufl.cross(self.r, velocity)[i] * self.dx for i in range(3)]
        return lin, ang

    def kinetic_energy(self, velocity) -> ufl.Form:
        """(1/2) qd^T M qd (functional)."""
        m = self.c
        return plate_forms.kinetic_energy_density(velocity, m.rho, m.thickness) * self.dx

    def von_mises(self, z: float):
        """von Mises stress at height z through the thickness (UFL expression)."""
        eps0, kappa = self.strains()
        m = self.c
        s = plate_forms.stresses(eps0, kappa, m.E, m.nu, m.thickness, z, self.alpha,
                                 self.T0, self.T1)
        return plate_forms.von_mises(s)

    # -- degrees of freedom ------------------------------------------------------------
    def vertices_where(self, marker: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """Local vertices whose material coordinates (3, n) satisfy ``marker``."""
        return dmesh.locate_entities(self.mesh, 0, marker)

    def dofs(self, vertices: np.ndarray, slots: Sequence[str] = ANCF_SLOTS) -> np.ndarray:
        """Local block DOFs (each 3 components) of the ANCF ``slots`` at ``vertices``."""
        unknown = [s for s in slots if s not in ANCF_SLOTS]
        if unknown:
            raise ValueError(f"unknown ANCF slot(s) {unknown}; choose from {ANCF_SLOTS}")
        perm, _ = self.frame.to_ancf()
        blocks = vertex_dofs(self.V, vertices)
        cols = [perm[ANCF_SLOTS.index(s)] for s in slots]
        return np.unique(blocks[:, cols].ravel()).astype(np.int32)

    def fix(self, vertices: np.ndarray, slots: Sequence[str] = ANCF_SLOTS,
            values: fem.Function | None = None) -> fem.DirichletBC:
        """Dirichlet condition holding the ``slots`` of ``vertices`` at ``values`` (default:
        the reference configuration): a clamp with all slots, a simple support with
        ("r", slope along the edge)."""
        return compat.dirichletbc(self.R if values is None else values,
                                  self.dofs(vertices, slots))

    def edge_measure(self, marker: Callable[[np.ndarray], np.ndarray]) -> ufl.Measure:
        """Measure over the boundary edges whose material coordinates satisfy ``marker``."""
        fdim = self.mesh.topology.dim - 1
        facets = dmesh.locate_entities_boundary(self.mesh, fdim, marker)
        order = np.argsort(facets)
        tags = dmesh.meshtags(self.mesh, fdim, facets[order].astype(np.int32),
                              np.ones(len(facets), dtype=np.int32))
        return ufl.Measure("ds", domain=self.mesh, subdomain_data=tags, subdomain_id=1,
                           metadata=self.dx.metadata())

    def vertex_coordinates(self, vertices: np.ndarray) -> np.ndarray:
        """Material coordinates (n, 2) of local vertices."""
        return vertex_coordinates(self.mesh, vertices)

    @property
    def num_dofs(self) -> int:
        """Global number of position DOFs (48 per element before sharing, Eq. 2)."""
        im = self.V.dofmap.index_map
        return im.size_global * self.V.dofmap.index_map_bs
