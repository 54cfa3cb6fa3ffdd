"""The ANCF thin-plate element on DOLFINx: a Bogner-Fox-Schmit (bicubic Hermite) space.

Per vertex the BFS space holds r, dr/dxi, dr/deta, d2r/dxi deta in the cell's *reference*
coordinates; with one axis-aligned Jacobian shared by every cell these are a diagonal
rescaling (and a permutation) of the ANCF nodal coordinates r, r_x, r_y, r_xy of Eq. (2).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ufl
from mpi4py import MPI
from dolfinx import fem, mesh as dmesh

from . import compat

# Local DOF order of a vertex in the BFS space (compat._BFS_DERIVATIVES).
VALUE, D_XI, D_ETA, D_XI_ETA = 0, 1, 2, 3
_REF_VERTICES = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])


class MeshNotSupportedError(ValueError):
    """The mesh cannot carry the BFS/ANCF plate element."""


@dataclass(frozen=True)
class CellFrame:
    """The uniform cell Jacobian J = [dX/dxi, dX/deta] of a plate mesh.

    ``axis[k]`` is the material axis (0: x, 1: y) that reference direction k runs along and
    ``scale[k]`` its signed length, so d/dxi_k = scale[k] * d/dX_axis[k].
    """

    jacobian: np.ndarray
    axis: tuple[int, int]
    scale: tuple[float, float]

    def to_ancf(self) -> np.ndarray:
        """Factors f with (r, r_x, r_y, r_xy) = f * (value, d/dxi, d/deta, d2/dxi deta)
        reordered to ANCF order; returns (perm, factor): ancf[i] = dof[perm[i]] * factor[i]."""
        ix = self.axis.index(0)
        iy = self.axis.index(1)
        perm = np.array([VALUE, 1 + ix, 1 + iy, D_XI_ETA])
        factor = np.array([1.0, 1.0 / self.scale[ix], 1.0 / self.scale[iy],
                           1.0 / (self.scale[0] * self.scale[1])])
        return perm, factor


def cell_frame(msh: dmesh.Mesh, rtol: float = 1e-10) -> CellFrame:
    """Check that every cell of a quadrilateral plate mesh has one axis-aligned Jacobian.

    The BFS derivative DOFs are shared between cells correctly only then (docs/design.md
    section 2). Raises MeshNotSupportedError naming what is wrong; all ranks agree.
    """
    comm = msh.comm
    problem = ""
    if msh.topology.cell_type != dmesh.CellType.quadrilateral:
        problem = f"cells are {msh.topology.cell_type.name}, the plate element needs quadrilaterals"
    elif msh.topology.dim != 2:
        problem = f"topological dimension {msh.topology.dim}, the plate element needs 2"
    J = np.zeros((2, 2))
    local_ok = 1
    if not problem:
        x = msh.geometry.x[:, :2]
        dm = compat.geometry_dofmap(msh)[:, :4]
        if len(dm) > 0:
            p = x[dm]  # (cells, 4, 2) vertices in reference order (0,0),(1,0),(0,1),(1,1)
            Js = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # columns dX/dxi, dX/deta
            bilinear = p[:, 3] - p[:, 1] - p[:, 2] + p[:, 0]
            J = Js[0]
            size = np.abs(J).max()
            if (np.abs(Js - J).max() > rtol * size) or (np.abs(bilinear).max() > rtol * size):
                local_ok = 0
    if not problem:
        Jall = comm.allgather(J if len(compat.geometry_dofmap(msh)) > 0 else None)
        ok = comm.allreduce(local_ok, op=MPI.MIN)
        Js = [j for j in Jall if j is not None]
        J = Js[0]
        size = np.abs(J).max()
        if not ok or any(np.abs(j - J).max() > rtol * size for j in Js):
            problem = ("cells do not share one Jacobian (mixed cell sizes or orientations); "
                       "the BFS plate element needs a structured mesh such as create_rectangle")
        else:
            axes = []
            for k in range(2):
                col = J[:, k]
                a = int(np.argmax(np.abs(col)))
                if abs(col[1 - a]) > rtol * size:
                    problem = "cells are not aligned with the material x/y axes"
                axes.append(a)
            if not problem and axes[0] == axes[1]:
                problem = "degenerate cells"
    problem = comm.bcast(problem, root=0)
    if problem:
        raise MeshNotSupportedError(f"Plate mesh not supported: {problem}.")
    return CellFrame(jacobian=J, axis=(axes[0], axes[1]),
                     scale=(float(J[axes[0], 0]), float(J[axes[1], 1])))


def position_space(msh: dmesh.Mesh) -> tuple[fem.FunctionSpace, CellFrame]:
    """The ANCF position space: BFS^3, 48 DOFs per element (Eq. 2), and the cell frame."""
    frame = cell_frame(msh)
    return compat.function_space(msh, compat.bfs_element((3,))), frame


def scalar_hermite_space(msh: dmesh.Mesh) -> tuple[fem.FunctionSpace, CellFrame]:
    """A scalar BFS space (16 DOFs per element), e.g. for temperatures."""
    frame = cell_frame(msh)
    return compat.function_space(msh, compat.bfs_element()), frame


def _reference_derivatives(expr, frame: CellFrame):
    """UFL expressions of expr, d/dxi, d/deta, d2/dxi deta (uniform Jacobian)."""
    J = frame.jacobian
    g = ufl.grad(expr)
    H = ufl.grad(g)
    j0 = ufl.as_vector([float(J[0, 0]), float(J[1, 0])])
    j1 = ufl.as_vector([float(J[0, 1]), float(J[1, 1])])
    d0 = ufl.dot(g, j0)
    d1 = ufl.dot(g, j1)
    d01 = ufl.dot(ufl.dot(H, j1), j0)
    return expr, d0, d1, d01


def hermite_interpolate(u: fem.Function, frame: CellFrame, builder) -> None:
    """Set u to the Hermite interpolant of the map X -> builder(X) (UFL, X = material coords).

    Nodal values and derivatives are evaluated exactly at the vertices, so bicubic maps
    (flat, translated, rotated, folded panels) are reproduced exactly.
    """
    V = u.function_space
    msh = V.mesh
    X = ufl.SpatialCoordinate(msh)
    expr = builder(X)
    shape = expr.ufl_shape
    if not ufl.domain.extract_domains(expr):  # a constant map: make it depend on X formally
        expr = expr + (X[0] - X[0]) * (ufl.as_vector([1.0] * shape[0]) if shape else 1.0)
    parts = _reference_derivatives(expr, frame)
    stacked = ufl.as_vector([p[i] for p in parts for i in range(shape[0])]) if shape else \
        ufl.as_vector(list(parts))
    bs = shape[0] if shape else 1
    e = compat.expression(stacked, _REF_VERTICES)
    num_cells = msh.topology.index_map(msh.topology.dim).size_local + \
        msh.topology.index_map(msh.topology.dim).num_ghosts
    cells = np.arange(num_cells, dtype=np.int32)
    vals = compat.eval_expression(e, msh, cells).reshape(num_cells, 4, 4, bs)  # cell, vertex, dof, comp
    dofs = compat.cell_dofs_array(V)[:num_cells]
    arr = u.x.array.reshape(-1, bs)
    for v in range(4):
        blocks = dofs[:, V.dofmap.dof_layout.entity_dofs(0, v)]  # (cells, 4)
        arr[blocks] = vals[:, v]
    u.x.scatter_forward()


def vertex_dofs(V: fem.FunctionSpace, vertices: np.ndarray) -> np.ndarray:
    """Local block DOF indices (n, 4) of the given local vertices, in BFS local order."""
    msh = V.mesh
    tdim = msh.topology.dim
    compat.create_connectivity(msh, 0, tdim)
    compat.create_connectivity(msh, tdim, 0)
    v2c = msh.topology.connectivity(0, tdim)
    c2v = compat.adjacency_array(msh.topology.connectivity(tdim, 0))
    dofs = compat.cell_dofs_array(V)
    layout = np.array([V.dofmap.dof_layout.entity_dofs(0, k) for k in range(4)])
    cells = np.array([v2c.links(v)[0] for v in vertices], dtype=np.int32)
    local = np.argmax(c2v[cells] == np.asarray(vertices)[:, None], axis=1)
    return dofs[cells[:, None], layout[local]]


def dof_weights(V: fem.FunctionSpace) -> np.ndarray:
    """Per entry of a Function's array on ``V`` (owned and ghost, blocks unrolled): the largest
    value its basis function takes in a cell. 1 for Lagrange spaces; for the BFS space 1 for
    a value, 4/27 for a reference derivative (the cubic Hermite slope function s (1 - s)^2
    peaks at s = 1/3) and (4/27)^2 for the mixed one. An error e_i of entry i moves the
    field by at most weight_i * |e_i| in the value's unit (the plate: metres)."""
    im = V.dofmap.index_map
    w = np.ones(im.size_local + im.num_ghosts)
    if V.dofmap.dof_layout.num_entity_dofs(0) == 4:  # the BFS space: 4 DOFs per vertex
        dofs = compat.cell_dofs_array(V)
        layout = np.array([V.dofmap.dof_layout.entity_dofs(0, k) for k in range(4)])
        slope = 4.0 / 27.0
        for slot, weight in ((D_XI, slope), (D_ETA, slope), (D_XI_ETA, slope * slope)):
            w[dofs[:, layout[:, slot]].ravel()] = weight
    return np.repeat(w, V.dofmap.index_map_bs)


def vertex_coordinates(msh: dmesh.Mesh, vertices: np.ndarray) -> np.ndarray:
    """Material coordinates (n, 2) of local vertices."""
    tdim = msh.topology.dim
    compat.create_connectivity(msh, tdim, 0)
    c2v = compat.adjacency_array(msh.topology.connectivity(tdim, 0))
    gdm = compat.geometry_dofmap(msh)
    num_v = msh.topology.index_map(0).size_local + msh.topology.index_map(0).num_ghosts
    v2g = np.zeros(num_v, dtype=np.int64)
    v2g[c2v.ravel()] = gdm[:, :4].ravel()
    return msh.geometry.x[v2g[np.asarray(vertices)], :2]
