"""The geometry of the paper's scenes, placed in the global frame, for looking at before a run.

- ``satellite``: the Sec. 7.1 hub (a cube centred at the origin) and the array clamped along
  its root edge to the face x = hub/2, centred in y, in the plane z = 0 (Fig. 12, Table 1).
- ``FoldedArray`` / ``deployment``: one side of the Sec. 7.2 array (Fig. 20): n equal panels
  stowed as a zig-zag in the x-z plane with the angle theta_0 between neighbours (or panel 1
  flat on the face and the others zig-zagged from its lower edge), hinged to each other
  along their y edges and to the satellite's face x = 1 m.

``write`` exports a list of parts with meshio (quadrilateral panels and hexahedral boxes in
one file with a ``part`` cell array), e.g. ``python -m meshes deployment geometry.vtu``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import meshio
import numpy as np

from .panel import VTK_TO_TENSOR, PanelMesh, rectangle

#: hexahedron vertices of the box [-1, 1]^3 in VTK order
_HEX = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                 [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)


@dataclass(frozen=True)
class Part:
    """One body of a scene: ``points`` (n, 3) and ``cells`` of meshio type ``kind``
    ("quad" in VTK order for a panel, "hexahedron" for a rigid box)."""

    name: str
    points: np.ndarray
    cells: np.ndarray
    kind: str


def placed_panel(name: str, mesh: PanelMesh, origin, ex, ey) -> Part:
    """A flat panel whose material point (x, y) sits at origin + x ex + y ey."""
    o, ex, ey = (np.asarray(v, dtype=float) for v in (origin, ex, ey))
    pts = o + mesh.points[:, :1] * ex + mesh.points[:, 1:2] * ey
    return Part(name, pts, mesh.cells[:, VTK_TO_TENSOR], "quad")


def box(name: str, center, half_sizes, rotation=None) -> Part:
    """A rigid box of half sizes (m) about ``center``, turned by ``rotation`` (3 x 3)."""
    A = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    pts = np.asarray(center, dtype=float) + (_HEX * np.asarray(half_sizes, dtype=float)) @ A.T
    return Part(name, pts, np.arange(8)[None], "hexahedron")


def satellite(length: float = 8.0, width: float = 1.0, nx: int = 16, ny: int = 2,
              hub_size: float = 2.0) -> list[Part]:
    """Sec. 7.1 (Fig. 12): the hub cube and the flat array along +x from the face x = hub/2."""
    h = 0.5 * hub_size
    array = placed_panel("array", rectangle(length, width, nx, ny), (h, -0.5 * width, 0.0),
                         (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    return [box("hub", (0.0, 0.0, 0.0), (h, h, h)), array]


#: stowed configurations of ``FoldedArray``
STOWED = ("zigzag", "face_desc")


@dataclass(frozen=True)
class FoldedArray:
    """Stowed and deployed geometry of one side of the Sec. 7.2 array (Fig. 20).

    Panel k (k = 0, 1, ...) runs from hinge point h_k in the stowed direction d_k: h_0 = A
    on the satellite's face, h_n = D the tip. Deployed: all panels flat, h_k = A + k a e_x.

    ``stowed`` = "zigzag": all panels in one Z-stack from A, d_k = (+-cos(theta_0/2), 0,
    sin(theta_0/2)) (+ for even k), so the tip starts on the hinge line (s0 = 0).
    "face_desc": panel 1 stowed flat against the satellite face, hanging down from A
    (d_0 = -e_z, the fold at P = h_1 at 90 deg), panels 2-n Z-folded descending from P,
    d_k = (+-cos(theta_0/2), 0, -sin(theta_0/2)) (+ for odd k), panel 2 on top; the tip
    then starts one stowed panel out, x_D(0) - x_A = a cos(theta_0/2): Eq. (55)'s
    s0 = 0.25 L^P cos(theta_0/2) for four panels. Put ``hinge_x`` = face + h/2 so that
    panel 1's mid-surface lies h/2 off the face."""

    length: float = 5.0          # L^P (m), all panels deployed
    width: float = 1.0           # W^P (m)
    n_panels: int = 4
    theta0: float = np.deg2rad(2.0)
    hinge_x: float = 1.0         # satellite face (2 m cube centred at the origin)
    hinge_z: float = 0.0
    stowed: str = "zigzag"       # one of STOWED

    def __post_init__(self) -> None:
        for name in ("length", "width", "theta0"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{type(self).__name__}.{name} must be positive, got "
                                 f"{getattr(self, name)!r}")
        if int(self.n_panels) != self.n_panels or self.n_panels < 2:
            raise ValueError(f"{type(self).__name__}.n_panels must be an integer >= 2, got "
                             f"{self.n_panels!r}")
        if self.stowed not in STOWED:
            raise ValueError(f"{type(self).__name__}.stowed must be one of {STOWED}, got "
                             f"{self.stowed!r}")

    @property
    def panel_length(self) -> float:
        return self.length / self.n_panels

    def direction(self, k: int) -> np.ndarray:
        """Stowed direction d_k of panel k's material x axis."""
        c, s = np.cos(0.5 * self.theta0), np.sin(0.5 * self.theta0)
        if self.stowed == "face_desc":
            if k == 0:
                return np.array([0.0, 0.0, -1.0])
            return np.array([c if k % 2 == 1 else -c, 0.0, -s])
        return np.array([c if k % 2 == 0 else -c, 0.0, s])

    def stowed_hinge(self, k: int) -> np.ndarray:
        """h_k: k = 0 the satellite hinge A, k = n_panels the tip D."""
        p = np.array([self.hinge_x, 0.0, self.hinge_z])
        for j in range(k):
            p = p + self.panel_length * self.direction(j)
        return p

    def deployed_hinge(self, k: int) -> np.ndarray:
        return np.array([self.hinge_x + k * self.panel_length, 0.0, self.hinge_z])

    @property
    def s0(self) -> float:
        """x_D(0) - x_A: the drive's initial value for this geometry (Eq. 55)."""
        return float(self.stowed_hinge(self.n_panels)[0] - self.hinge_x)


def deployment(geometry: FoldedArray | None = None, nx: int = 4, ny: int = 2,
               stowed: bool = True) -> list[Part]:
    """Sec. 7.2 (Fig. 20): the satellite cube and the panels, stowed (b) or deployed."""
    g = geometry or FoldedArray()
    mesh = rectangle(g.panel_length, g.width, nx, ny)
    ey = np.array([0.0, 1.0, 0.0])
    parts = [box("satellite", (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))]
    for k in range(g.n_panels):
        if stowed:
            origin, ex = g.stowed_hinge(k), g.direction(k)
        else:
            origin, ex = g.deployed_hinge(k), np.array([1.0, 0.0, 0.0])
        parts.append(placed_panel(f"panel{k + 1}", mesh, origin - 0.5 * g.width * ey, ex, ey))
    return parts


def write(path: str | Path, parts: Sequence[Part]) -> None:
    """One meshio file with every part; cell array ``part`` numbers them in order and the
    field data maps each part's name to [number, dimension] (as Gmsh's physical groups)."""
    points, blocks, ids, offset = [], [], [], 0
    for i, p in enumerate(parts):
        points.append(p.points)
        blocks.append((p.kind, p.cells + offset))
        ids.append(np.full(len(p.cells), i, dtype=np.int32))
        offset += len(p.points)
    mesh = meshio.Mesh(np.concatenate(points), blocks, cell_data={"part": ids},
                       field_data={p.name: np.array([i, 2 if p.kind == "quad" else 3])
                                   for i, p in enumerate(parts)})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # XDMF inline (XML) so that no HDF5 side file is needed for a few hundred points
    meshio.write(path, mesh, **({"data_format": "XML"} if path.suffix == ".xdmf" else {}))
