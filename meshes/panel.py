"""Panel meshes the ANCF thin-plate element can carry (Sec. 2, Fig. 1).

The bicubic Hermite (Bogner-Fox-Schmit) element of Eq. (2) stores r, r_x, r_y, r_xy at the
nodes. Its slopes are shared correctly between cells only when every cell is an
axis-aligned rectangle a_e x b_e of the same size, and the cells meet corner to corner (no
hanging nodes). A ``PanelMesh`` is such a mesh in material coordinates (x, y) of the flat,
unstressed plate, with the cell's vertices in tensor-product order (0,0), (1,0), (0,1),
(1,1) -- the order DOLFINx uses for quadrilaterals.

``read`` takes a user's mesh from any file meshio reads (.msh, .xdmf, .vtu, ...) and checks
it; a mesh the element cannot carry is refused with one line that names the file and the
first cell that breaks the rule.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import meshio
import numpy as np

#: meshio / VTK / Gmsh order a quadrilateral's vertices counter-clockwise; DOLFINx takes
#: tensor-product order. ``cells_vtk[:, VTK_TO_TENSOR]`` converts (and back: it is its own
#: inverse).
VTK_TO_TENSOR = np.array([0, 1, 3, 2])


class PanelMeshError(ValueError):
    """The mesh cannot carry the ANCF plate element."""


@dataclass(frozen=True)
class PanelMesh:
    """Equal axis-aligned rectangles: ``points`` (n, 2) in m, ``cells`` (m, 4) vertex indices
    in tensor-product order, every cell spanning ``cell_size`` = (a_e, b_e)."""

    points: np.ndarray
    cells: np.ndarray

    @property
    def cell_size(self) -> tuple[float, float]:
        p = self.points[self.cells[0]]
        return float(p[1, 0] - p[0, 0]), float(p[2, 1] - p[0, 1])

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners of the panel's bounding box."""
        return self.points.min(axis=0), self.points.max(axis=0)

    def to_meshio(self, z: float = 0.0) -> meshio.Mesh:
        """The mesh in the plane z (VTK vertex order), e.g. for ``meshio.write``."""
        pts = np.column_stack([self.points, np.full(len(self.points), float(z))])
        return meshio.Mesh(pts, [("quad", self.cells[:, VTK_TO_TENSOR])])


def rectangle(length: float, width: float, nx: int, ny: int,
              origin: tuple[float, float] = (0.0, 0.0)) -> PanelMesh:
    """Structured nx x ny mesh of [0, length] x [0, width] shifted by ``origin``."""
    for name, v in (("length", length), ("width", width)):
        if not (np.isfinite(v) and v > 0):
            raise PanelMeshError(f"panel {name} must be a positive length (m), got {v!r}")
    for name, n in (("nx", nx), ("ny", ny)):
        if int(n) != n or n < 1:
            raise PanelMeshError(f"{name} must be a positive integer, got {n!r}")
    nx, ny = int(nx), int(ny)
    x = np.linspace(0.0, length, nx + 1) + origin[0]
    y = np.linspace(0.0, width, ny + 1) + origin[1]
    X, Y = np.meshgrid(x, y, indexing="xy")
    points = np.column_stack([X.ravel(), Y.ravel()])
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    v0 = (j * (nx + 1) + i).ravel()
    cells = np.column_stack([v0, v0 + 1, v0 + nx + 1, v0 + nx + 2])
    return PanelMesh(points, cells)


def check(points: np.ndarray, quads_ccw: np.ndarray, source: str = "mesh",
          rtol: float = 1e-9) -> PanelMesh:
    """Check quadrilaterals (vertices counter- or clockwise, as meshio gives them) for what
    the element needs and return them as a ``PanelMesh``; raises ``PanelMeshError``.

    Points may be 3D if they lie in one plane z = const (the material plane)."""
    pts = np.asarray(points, dtype=float)
    cells = np.asarray(quads_ccw, dtype=np.int64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3) or len(pts) == 0:
        raise PanelMeshError(f"{source}: points must be an (n, 2) or (n, 3) array")
    if cells.ndim != 2 or cells.shape[1] != 4 or len(cells) == 0:
        raise PanelMeshError(f"{source}: no quadrilateral cells (the plate element needs "
                             "quadrilaterals)")
    if not np.all(np.isfinite(pts)):
        raise PanelMeshError(f"{source}: points are not all finite")
    size = float(np.ptp(pts, axis=0).max())
    tol = rtol * max(size, 1.0)
    if pts.shape[1] == 3:
        if np.ptp(pts[:, 2]) > tol:
            raise PanelMeshError(f"{source}: points are not in one plane z = const; give the "
                                 "flat, unstressed panel in material coordinates (x, y)")
        pts = pts[:, :2]
    if cells.min() < 0 or cells.max() >= len(pts):
        raise PanelMeshError(f"{source}: cells refer to points that do not exist")
    used = np.unique(cells)
    keep = np.full(len(pts), -1, dtype=np.int64)
    keep[used] = np.arange(len(used))
    pts, cells = pts[used], keep[cells]
    p = pts[cells]                                          # (m, 4, 2)
    lo, hi = p.min(axis=1), p.max(axis=1)
    corners = np.stack([lo, np.column_stack([hi[:, 0], lo[:, 1]]),
                        np.column_stack([lo[:, 0], hi[:, 1]]), hi], axis=1)
    # each vertex must sit on one corner of its cell's bounding box, all four corners taken
    d = np.linalg.norm(p[:, :, None, :] - corners[:, None, :, :], axis=3)   # (m, 4 v, 4 c)
    slot = d.argmin(axis=2)
    on_corner = d.min(axis=2) <= tol
    distinct = np.sort(slot, axis=1) == np.arange(4)
    bad = np.flatnonzero(~(on_corner.all(axis=1) & distinct.all(axis=1)))
    if len(bad):
        raise PanelMeshError(f"{source}: cell {bad[0]} is not an axis-aligned rectangle "
                             f"(vertices {p[bad[0]].tolist()})")
    sizes = hi - lo
    if np.any(sizes.min(axis=1) <= tol):
        raise PanelMeshError(f"{source}: cell {int(np.argmin(sizes.min(axis=1)))} is degenerate")
    ref = sizes[0]
    off = np.flatnonzero(np.abs(sizes - ref).max(axis=1) > tol)
    if len(off):
        raise PanelMeshError(f"{source}: cells differ in size: cell 0 is {ref[0]:g} x {ref[1]:g} "
                             f"m, cell {off[0]} is {sizes[off[0], 0]:g} x {sizes[off[0], 1]:g} m "
                             "(the element needs one cell size)")
    lattice = (lo - lo.min(axis=0)) / ref
    if np.abs(lattice - np.round(lattice)).max() > 1e-6:
        raise PanelMeshError(f"{source}: cells are not on one grid (a cell is offset by a "
                             "fraction of the cell size: hanging nodes)")
    order = np.argsort(slot, axis=1)                        # vertex taking corner 0, 1, 2, 3
    tensor = np.take_along_axis(cells, order, axis=1)
    key = np.round(pts / tol).astype(np.int64)
    _, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    if np.any(counts > 1):
        dup = np.flatnonzero(counts > 1)[0]
        raise PanelMeshError(f"{source}: several points at {pts[first[dup]].tolist()}: cells "
                             "must share their corner points (a conforming mesh)")
    cell_key = np.sort(tensor, axis=1)
    if len(np.unique(cell_key, axis=0)) != len(cell_key):
        raise PanelMeshError(f"{source}: a cell is given twice")
    return PanelMesh(pts, tensor)


def read(path: str | Path) -> PanelMesh:
    """Read a user's panel mesh with meshio (.msh, .xdmf, .vtu, ...) and check it."""
    path = Path(path)
    if not path.is_file():
        raise PanelMeshError(f"{path}: no such mesh file")
    try:
        m = meshio.read(path)
    except Exception as err:  # meshio raises many types for unreadable files
        raise PanelMeshError(f"{path}: meshio cannot read it ({err})") from None
    quads = [b.data for b in m.cells if b.type == "quad"]
    others = sorted({b.type for b in m.cells if b.type in ("triangle", "quad8", "quad9",
                                                            "triangle6")})
    if not quads:
        what = f" (it has {', '.join(others)})" if others else ""
        raise PanelMeshError(f"{path}: no quadrilateral cells{what}; the plate element needs "
                             "4-node quadrilaterals")
    if others:
        raise PanelMeshError(f"{path}: mixes quadrilaterals with {', '.join(others)}; the "
                             "plate element needs 4-node quadrilaterals only")
    return check(m.points, np.concatenate(quads), source=str(path))
