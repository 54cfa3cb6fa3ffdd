"""Every call that differs between DOLFINx 0.5 (Debian 12) and 0.9 (Debian 13).

The rest of rftc-fem imports these names and never looks at a version number.
"""
from __future__ import annotations

import functools
import logging
import os
import shlex
import subprocess
import sysconfig
from pathlib import Path

import numpy as np
import basix
import dolfinx
import ufl
from dolfinx import fem, geometry
from dolfinx.fem import petsc as _petsc
from mpi4py import MPI
from petsc4py import PETSc

DOLFINX_VERSION = tuple(int(p) for p in dolfinx.__version__.split(".")[:2])
_LEGACY = DOLFINX_VERSION < (0, 8)

if _LEGACY:
    import basix.ufl_wrapper as _bu
else:
    import basix.ufl as _bu


class _BelowWarning(logging.Filter):
    """Lets warnings and errors through, nothing less."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.WARNING


_QUIET = _BelowWarning()


def _compiler_output_at_debug(jit_call):
    """Run a call that may JIT-compile with the compiler's chatter shown only at DEBUG.

    FFCx builds each module with cffi, whose distutils sets the *root* logger to INFO for
    the build and logs every gcc command line there (and FFCx logs its own INFO lines):
    below DEBUG these records are dropped; warnings and errors still pass.
    """
    @functools.wraps(jit_call)
    def call(*args, **kwargs):
        if logging.getLogger().getEffectiveLevel() <= logging.DEBUG:
            return jit_call(*args, **kwargs)
        loggers = (logging.getLogger(), logging.getLogger("ffcx"))
        for lg in loggers:
            lg.addFilter(_QUIET)
        try:
            return jit_call(*args, **kwargs)
        finally:
            for lg in loggers:
                lg.removeFilter(_QUIET)
    return call


# Basix derivative indices (0,0) (1,0) (0,1) (1,1) picked at each vertex: value, d/dxi,
# d/deta, d2/dxi deta -- the Bogner-Fox-Schmit DOFs (docs/design.md, section 2).
_BFS_DERIVATIVES = (0, 1, 2, 4)


def _bfs_basix_element():
    """The bicubic Hermite (BFS) element on the reference quadrilateral, as a Basix element."""
    verts = [np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]]),
             np.array([[0.0, 1.0]]), np.array([[1.0, 1.0]])]
    x = [verts, [np.zeros((0, 2))] * 4, [np.zeros((0, 2))], []]
    mv = np.zeros((4, 1, 1, 6))
    for k, d in enumerate(_BFS_DERIVATIVES):
        mv[k, 0, 0, d] = 1.0
    M = [[mv.copy() for _ in range(4)], [np.zeros((0, 1, 0, 6))] * 4,
         [np.zeros((0, 1, 0, 6))], []]
    if _LEGACY:
        return basix.create_custom_element(
            basix.CellType.quadrilateral, [], np.eye(16), x, M, 2,
            basix.MapType.identity, False, 3, 3)
    return basix.create_custom_element(
        basix.CellType.quadrilateral, [], np.eye(16), x, M, 2, basix.MapType.identity,
        basix.SobolevSpace.H2, False, 3, 3, basix.PolysetType.standard)


def bfs_element(shape: tuple[int, ...] = ()):
    """UFL element of the BFS space, scalar or blocked (e.g. ``shape=(3,)`` for r)."""
    if _LEGACY:
        e = _bu.BasixElement(_bfs_basix_element())
        return _bu.VectorElement(e, shape[0]) if shape else e
    e = _bu.wrap_element(_bfs_basix_element()) if hasattr(_bu, "wrap_element") else \
        _bu._BasixElement(_bfs_basix_element())
    return _bu.blocked_element(e, shape=shape) if shape else e


def lagrange_element(mesh: dolfinx.mesh.Mesh, degree: int, shape: tuple[int, ...] = ()):
    """Continuous Lagrange (Q) element on the mesh's cell, scalar or vector."""
    cell = mesh.ufl_cell()
    if _LEGACY:
        if shape:
            return ufl.VectorElement("Lagrange", cell, degree, dim=shape[0])
        return ufl.FiniteElement("Lagrange", cell, degree)
    return _bu.element("Lagrange", mesh.basix_cell(), degree, shape=shape)


def create_quadrilateral_mesh(comm, cells: np.ndarray, points: np.ndarray) -> dolfinx.mesh.Mesh:
    """A 2D mesh of 4-node quadrilaterals from ``cells`` (tensor-product vertex order) and
    ``points`` (n, 2), given on rank 0 (other ranks pass empty arrays); DOLFINx distributes it."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 4)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if _LEGACY:
        domain = ufl.Mesh(ufl.VectorElement("Lagrange", "quadrilateral", 1))
    else:
        domain = ufl.Mesh(_bu.element("Lagrange", "quadrilateral", 1, shape=(2,)))
    return dolfinx.mesh.create_mesh(comm, cells, points, domain)


@_compiler_output_at_debug
def function_space(mesh: dolfinx.mesh.Mesh, element) -> fem.FunctionSpace:
    """A DOLFINx function space from a UFL/Basix element."""
    if _LEGACY:
        return fem.FunctionSpace(mesh, element)
    return fem.functionspace(mesh, element)


@_compiler_output_at_debug
def dg0_space(mesh: dolfinx.mesh.Mesh) -> fem.FunctionSpace:
    """Cellwise constants (DG0) on the mesh."""
    if _LEGACY:
        return fem.FunctionSpace(mesh, ("DG", 0))
    return fem.functionspace(mesh, ("DG", 0))


def petsc_vec(u: fem.Function):
    """The PETSc vector behind a Function."""
    return u.vector if _LEGACY else u.x.petsc_vec


def geometry_dofmap(mesh: dolfinx.mesh.Mesh) -> np.ndarray:
    """Geometry dofmap as an array (num_cells, nodes_per_cell)."""
    dm = mesh.geometry.dofmap
    if _LEGACY:
        return dm.array.reshape(dm.num_nodes, -1)
    return np.asarray(dm)


def cell_dofs_array(V: fem.FunctionSpace) -> np.ndarray:
    """Cell-to-(block)DOF map as an array (num_cells, dofs_per_cell)."""
    dl = V.dofmap.list
    if _LEGACY:
        return dl.array.reshape(dl.num_nodes, -1)
    return np.asarray(dl)


def adjacency_array(adj) -> np.ndarray:
    """A fixed-degree adjacency list (e.g. quad cell -> 4 vertices) as an array."""
    return adj.array.reshape(adj.num_nodes, -1)


def create_connectivity(mesh: dolfinx.mesh.Mesh, d0: int, d1: int) -> None:
    """Make sure topology connectivity d0 -> d1 exists."""
    mesh.topology.create_connectivity(d0, d1)


def cells_of_points(mesh: dolfinx.mesh.Mesh, points: np.ndarray) -> np.ndarray:
    """For each point (n, 3), a local cell containing it, or -1."""
    tdim = mesh.topology.dim
    if _LEGACY:
        tree = geometry.BoundingBoxTree(mesh, tdim)
    else:
        tree = geometry.bb_tree(mesh, tdim)
    candidates = geometry.compute_collisions(tree, points) if _LEGACY else \
        geometry.compute_collisions_points(tree, points)
    colliding = geometry.compute_colliding_cells(mesh, candidates, points)
    cells = np.full(len(points), -1, dtype=np.int32)
    for i in range(len(points)):
        links = colliding.links(i)
        if len(links) > 0:
            cells[i] = links[0]
    return cells


@_compiler_output_at_debug
def expression(expr, points: np.ndarray) -> fem.Expression:
    """Compiled UFL expression evaluated at reference ``points`` (C flags as :func:`form`)."""
    if _LEGACY:
        return fem.Expression(expr, points, jit_params=_jit(None))
    return fem.Expression(expr, points, jit_options=_jit(None))


def interpolation_points(V: fem.FunctionSpace) -> np.ndarray:
    """Reference points at which V's element interpolates (the C++ element's method in
    DOLFINx 0.5 and 0.9)."""
    return V.element.interpolation_points()


def eval_expression(e: fem.Expression, mesh: dolfinx.mesh.Mesh, cells: np.ndarray) -> np.ndarray:
    """Values (num_cells, num_points * value_size) of an Expression on ``cells``."""
    if _LEGACY:
        return e.eval(cells)
    return e.eval(mesh, cells)


# reassociation of sums without the finite-math assumptions of -ffast-math
REASSOCIATE = ("-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math",
               "-fno-math-errno")


@functools.lru_cache(maxsize=None)
def _host_march() -> str | None:
    """The C compiler's name of this CPU (what -march=native means here), or None."""
    cc = (sysconfig.get_config_var("CC") or "cc").split()[0]
    try:
        out = subprocess.run([cc, "-march=native", "-Q", "--help=target"], capture_output=True,
                             text=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    for line in out.splitlines():
        words = line.split()
        if len(words) == 2 and words[0] == "-march=":
            return words[1]
    return None


def jit_compile_args() -> list[str]:
    """C flags of the FFCx kernels: ``-O3 -march=<this CPU> -g0`` and reassociation.

    The CPU is named (e.g. ``-march=znver2``), not ``native``: the flags are part of FFCx's
    cache key, so a cache shared by different CPUs never hands out a kernel built for
    another. ``REASSOCIATE`` lets GCC reorder the kernels' long sums of products, which is
    what vectorizes them (Jacobian kernels 1.3-1.5x, docs/benchmarks.md "C flags of the
    kernels"); unlike ``-ffast-math`` it keeps NaN and infinity (a diverging Newton
    iteration is still seen as one) and sets no process-wide flush-to-zero. Sums are
    rounded in another order, so results change at round-off. ``RFTC_JIT_CFLAGS`` replaces
    the flags (e.g. ``-O3 -g0`` for IEEE evaluation order).
    """
    env = os.environ.get("RFTC_JIT_CFLAGS")
    if env is not None:
        return shlex.split(env)
    march = _host_march()
    return ["-O3"] + ([f"-march={march}"] if march else []) + ["-g0", *REASSOCIATE]


def _jit(jit: dict | None) -> dict:
    # timeout: seconds to wait for another process compiling the same form into the shared
    # cache (FFCx's 10 s default fails test runs on a loaded machine)
    return {"cffi_extra_compile_args": jit_compile_args(), "timeout": 600, **(jit or {})}


def jit_cache_dir() -> Path:
    """DOLFINx's JIT cache directory (``get_parameters``, renamed ``get_options``)."""
    from dolfinx import jit
    get = getattr(jit, "get_options", None) or jit.get_parameters
    return Path(get()["cache_dir"])


@_compiler_output_at_debug
def form(f, options: dict | None = None, jit: dict | None = None):
    """Compile a UFL form (or nested list of forms); None entries stay None.

    ``options`` go to FFCx, ``jit`` to the C compilation (DOLFINx renamed both keywords;
    the C flags default to :func:`jit_compile_args`).
    """
    if _LEGACY:
        return fem.form(f, form_compiler_params=dict(options or {}), jit_params=_jit(jit))
    return fem.form(f, form_compiler_options=dict(options or {}), jit_options=_jit(jit))


def create_matrix_block(J):
    """PETSc matrix with the sparsity of a block of compiled bilinear forms."""
    return _petsc.create_matrix_block(J)


def create_matrix(a, mat_type: str | None = None):
    """PETSc matrix with the sparsity of one compiled bilinear form (e.g. ``"baij"``)."""
    return _petsc.create_matrix(a) if mat_type is None else _petsc.create_matrix(a, mat_type)


def assemble_matrix_into(A, a, bcs) -> None:
    """A <- one compiled bilinear form, BC rows/columns replaced by the identity."""
    A.zeroEntries()
    _petsc.assemble_matrix(A, a, bcs=bcs, diagonal=1.0)
    A.assemble()


def create_vector_block(L):
    """Ghosted PETSc vector of the block layout of compiled linear forms."""
    return _petsc.create_vector_block(L)


def create_vector(L):
    """Ghosted PETSc vector of one compiled linear form's space."""
    return _petsc.create_vector(L)


def assemble_vector_block(b, L, J, bcs, x0, scale: float) -> None:
    """b <- L with lifting and BC rows set to scale*(g - x0) (block layout); b zeroed first."""
    with b.localForm() as bl:
        bl.set(0.0)
    if _LEGACY:
        _petsc.assemble_vector_block(b, L, J, bcs=bcs, x0=x0, scale=scale)
    else:
        _petsc.assemble_vector_block(b, L, J, bcs=bcs, x0=x0, alpha=scale)


def assemble_vector_fields(b, L, parts) -> None:
    """b <- L (block layout) without Dirichlet conditions: each form into its ghosted vector
    of ``parts`` (ghosts accumulated), its owned values copied into b in turn. The same
    numbers as :func:`assemble_vector_block` with no BCs, without its lifting, which packs
    the coefficients of every Jacobian block only to add nothing."""
    arr = b.getArray(readonly=False)
    offset = 0
    for form, part in zip(L, parts):
        assemble_vector(form, part)
        n = part.getLocalSize()
        arr[offset:offset + n] = part.getArray(readonly=True)
        offset += n


def assemble_matrix_block(A, J, bcs, final: bool = True) -> None:
    """A <- block Jacobian with BC rows/columns replaced by the identity; A zeroed first.

    With ``final=False`` the matrix is only flushed, ready for more ADD_VALUES.
    """
    A.zeroEntries()
    _petsc.assemble_matrix_block(A, J, bcs=bcs, diagonal=1.0)
    A.assemble(PETSc.Mat.AssemblyType.FINAL if final else PETSc.Mat.AssemblyType.FLUSH)


def assemble_vector(L, b=None):
    """Assemble a compiled linear form into a (new) ghosted PETSc vector, ghosts accumulated."""
    if b is None:
        b = _petsc.assemble_vector(L)
    else:
        with b.localForm() as bl:
            bl.set(0.0)
        _petsc.assemble_vector(b, L)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    return b


def assemble_matrix(a, bcs=None):
    """Assemble a compiled bilinear form into a new assembled PETSc matrix."""
    A = _petsc.assemble_matrix(a, bcs=bcs or [])
    A.assemble()
    return A


def assemble_scalar(M) -> float:
    """Global value of a compiled functional (summed over ranks)."""
    local = fem.assemble_scalar(M)
    comm = M.mesh.comm if hasattr(M, "mesh") and M.mesh is not None else MPI.COMM_WORLD
    return comm.allreduce(local, op=MPI.SUM)


def set_bc(b: np.ndarray, bcs, x0: np.ndarray | None = None, scale: float = 1.0) -> None:
    """b[bc dofs] = scale * (g - x0) (or scale * g without x0) on an array."""
    if _LEGACY:
        fem.set_bc(b, bcs, x0, scale)
        return
    for bc in bcs:
        bc.set(b, x0, scale)


def dirichletbc(values: fem.Function, dofs: np.ndarray) -> fem.DirichletBC:
    """Dirichlet condition u[dofs] = values[dofs] (Function values: the BFS space refuses
    a Constant, docs/design.md, section 2)."""
    return fem.dirichletbc(values, dofs)


def bc_applies(bc: fem.DirichletBC, V: fem.FunctionSpace) -> bool:
    """True if the Dirichlet condition acts on (a subspace of) V."""
    W = bc.function_space
    W = getattr(W, "_cpp_object", W)
    return V._cpp_object.contains(W)
