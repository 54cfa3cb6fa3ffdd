# Panel meshes (meshes/panel.py) and scene geometry (meshes/scenes.py).
#
# A user's mesh read from a file must carry the ANCF element exactly as a generated one:
# checked against closed forms on an L-shaped panel (mass rho h A, zero strain energy under a
# rigid rotation, the membrane energy of a uniform stretch, Eq. 6), and every mesh the element
# cannot carry is refused with one line naming the problem.
from __future__ import annotations

import meshio
import numpy as np
import pytest
import ufl
from mpi4py import MPI

import meshes
from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.elements import cell_frame, hermite_interpolate
from rftc_fem.plate import Plate, panel_mesh

MAT = PlateMaterial(E=1.93e9, nu=0.3, rho=36.8, thickness=0.01)


def _l_shape(a: float = 0.5, b: float = 0.25) -> meshio.Mesh:
    """An L of 3 + 2 cells a x b in counter-clockwise (VTK) order, vertices rotated per cell."""
    blocks = [(i, 0) for i in range(3)] + [(0, 1), (0, 2)]
    pts, cells = {}, []
    for i, j in blocks:
        quad = []
        for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
            key = (i + di, j + dj)
            quad.append(pts.setdefault(key, len(pts)))
        k = (i + j) % 4
        cells.append(quad[k:] + quad[:k])            # any starting corner, same orientation
    xy = np.array([[a * p[0], b * p[1], 0.0] for p in pts])
    return meshio.Mesh(xy, [("quad", np.array(cells))])


@pytest.mark.serial
@pytest.mark.parametrize("suffix", [".msh", ".vtu"])
def test_user_mesh_carries_the_element(tmp_path, suffix):
    a, b = 0.5, 0.25
    path = tmp_path / f"panel{suffix}"
    kw = {"file_format": "gmsh22", "binary": False} if suffix == ".msh" else {}
    meshio.write(path, _l_shape(a, b), **kw)
    pm = meshes.read(path)
    assert pm.cell_size == pytest.approx((a, b), rel=1e-12)
    msh = panel_mesh(MPI.COMM_WORLD, pm)
    frame = cell_frame(msh)                          # the uniform-Jacobian check passes
    assert sorted(np.abs(frame.scale)) == pytest.approx(sorted([a, b]), rel=1e-12)
    plate = Plate(msh, MAT)
    area = 5 * a * b
    mass = compat.assemble_scalar(compat.form(MAT.rho * MAT.thickness * plate.dx))
    assert mass == pytest.approx(MAT.rho * MAT.thickness * area, rel=1e-12)

    c, s = np.cos(0.7), np.sin(0.7)                  # rigid rotation about z and x
    hermite_interpolate(plate.r, plate.frame,
                        lambda X: ufl.as_vector([c * X[0] - s * X[1], s * c * X[0] + c * c * X[1],
                                                 s * s * X[0] + s * c * X[1]]))
    energy = compat.assemble_scalar(compat.form(plate.strain_energy_density() * plate.dx))
    assert abs(energy) < 1e-20 * MAT.E * MAT.thickness * area + 1e-18

    lam = 1.01                                       # uniform stretch along x
    hermite_interpolate(plate.r, plate.frame,
                        lambda X: ufl.as_vector([lam * X[0], X[1], 0.0 * X[0]]))
    energy = compat.assemble_scalar(compat.form(plate.strain_energy_density() * plate.dx))
    eps = 0.5 * (lam ** 2 - 1.0)                     # Green-Lagrange, Eq. (6)
    exact = 0.5 * MAT.E / (1 - MAT.nu ** 2) * MAT.thickness * eps ** 2 * area
    assert energy == pytest.approx(exact, rel=1e-10)


def _write(tmp_path, points, cells, cell_type="quad"):
    path = tmp_path / "bad.vtu"
    meshio.write(path, meshio.Mesh(np.asarray(points, float), [(cell_type, np.asarray(cells))]))
    return path


SQUARE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]


@pytest.mark.serial
@pytest.mark.parametrize("points, cells, kind, message", [
    (SQUARE, [[0, 1, 2]], "triangle", "needs 4-node quadrilaterals"),
    ([[0, 0, 0], [1, 0, 0], [1.2, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]], "quad",
     "not an axis-aligned rectangle"),
    ([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.1]], [[0, 1, 2, 3]], "quad", "one plane"),
    (SQUARE + [[2.5, 0, 0], [2.5, 1, 0]], [[0, 1, 2, 3], [1, 4, 5, 2]], "quad",
     "cells differ in size"),
    (SQUARE + [[1, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0]], [[0, 1, 2, 3], [4, 5, 6, 7]], "quad",
     "share their corner points"),
    (SQUARE + [[1, 0.5, 0], [2, 0.5, 0], [2, 1.5, 0], [1, 1.5, 0]], [[0, 1, 2, 3], [4, 5, 6, 7]],
     "quad", "not on one grid"),
])
def test_unusable_meshes_are_refused(tmp_path, points, cells, kind, message):
    path = _write(tmp_path, points, cells, kind)
    with pytest.raises(meshes.PanelMeshError, match=message) as err:
        meshes.read(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


@pytest.mark.serial
def test_rectangle_matches_its_own_check():
    pm = meshes.rectangle(1.25, 1.0, 4, 2)
    again = meshes.check(pm.to_meshio().points, pm.to_meshio().cells[0].data)
    assert np.array_equal(again.points, pm.points) and np.array_equal(again.cells, pm.cells)
    assert pm.cell_size == pytest.approx((1.25 / 4, 0.5))


@pytest.mark.serial
def test_scene_geometry(tmp_path):
    theta0 = np.deg2rad(2.0)
    geo = meshes.FoldedArray(length=5.0, width=1.0, theta0=theta0)
    parts = meshes.deployment(geo, nx=4, ny=2)
    assert [p.name for p in parts] == ["satellite", "panel1", "panel2", "panel3", "panel4"]
    assert np.abs(parts[0].points).max() == pytest.approx(1.0)     # the 2 m cube
    d = [p.points[1] - p.points[0] for p in parts[1:]]             # material x of each panel
    for k in range(3):                                             # theta_0 between neighbours
        cos = -d[k] @ d[k + 1] / np.linalg.norm(d[k]) / np.linalg.norm(d[k + 1])
        assert np.arccos(np.clip(cos, -1, 1)) == pytest.approx(theta0, rel=1e-9)
    assert parts[1].points[:, 0].min() == pytest.approx(1.0)       # hinged on the face x = 1
    deployed = meshes.deployment(geo, stowed=False)
    assert deployed[-1].points[:, 0].max() == pytest.approx(1.0 + 5.0)
    assert np.ptp(np.concatenate([p.points for p in deployed[1:]])[:, 2]) == 0.0
    sat = meshes.satellite(8.0, 1.0, 16, 2)
    assert sat[1].points[:, 0].min() == pytest.approx(1.0)
    assert sat[1].points[:, 0].max() == pytest.approx(9.0)
    path = tmp_path / "deployment.vtu"
    meshes.write(path, parts)
    m = meshio.read(path)
    assert {c.type for c in m.cells} == {"hexahedron", "quad"}
    ids = np.concatenate(m.cell_data["part"])
    assert np.bincount(ids).tolist() == [1, 8, 8, 8, 8]


@pytest.mark.serial
def test_zigzag_geometry_is_its_closed_form():
    """The default stowed geometry: h_k = A + a sum_j d_j with d_j = (+-c, 0, s), exactly."""
    theta0, a = np.deg2rad(2.0), 1.25
    geo = meshes.FoldedArray(length=5.0, theta0=theta0)
    c, s = np.cos(0.5 * theta0), np.sin(0.5 * theta0)
    assert geo.stowed == "zigzag"
    for k in range(4):
        assert np.array_equal(geo.direction(k), [c if k % 2 == 0 else -c, 0.0, s])
    A = np.array([1.0, 0.0, 0.0])
    for k, h in enumerate([A, A + a * np.array([c, 0, s]), A + a * np.array([0, 0, 2 * s]),
                           A + a * np.array([c, 0, 3 * s]), A + a * np.array([0, 0, 4 * s])]):
        assert geo.stowed_hinge(k) == pytest.approx(h, abs=1e-15)
    assert abs(geo.s0) < 1e-15


@pytest.mark.serial
def test_face_desc_geometry():
    """Panel 1 flat on the satellite face below A, panels 2-4 a zig-zag descending from P:
    s0 = a cos(theta0/2) (Eq. 55), every panel a rigid motion of its flat mesh."""
    theta0, h = np.deg2rad(2.0), 0.01
    geo = meshes.FoldedArray(length=5.0, width=1.0, theta0=theta0, stowed="face_desc",
                             hinge_x=1.0 + 0.5 * h)
    a, n = geo.panel_length, geo.n_panels
    assert geo.s0 == pytest.approx(a * np.cos(0.5 * theta0), abs=1e-14)
    flat = meshes.rectangle(a, 1.0, 4, 2)
    parts = meshes.deployment(geo, nx=4, ny=2)[1:]
    for k, p in enumerate(parts):
        # rigid motion: every distance between mesh points as in the flat mesh
        dist = np.linalg.norm(p.points[:, None] - p.points[None], axis=-1)
        flat_dist = np.linalg.norm(flat.points[:, None, :2] - flat.points[None, :, :2], axis=-1)
        assert dist == pytest.approx(flat_dist, abs=1e-14), k
        assert np.linalg.norm(geo.stowed_hinge(k + 1) - geo.stowed_hinge(k)) == \
            pytest.approx(a, abs=1e-14)                               # edge along x: a
        assert np.ptp(p.points[:, 1]) == pytest.approx(1.0, abs=1e-14)   # width along y
    for k in range(n - 1):                      # adjacent panels share their hinge line
        far = parts[k].points[np.isclose(flat.points[:, 0], a)]
        near = parts[k + 1].points[np.isclose(flat.points[:, 0], 0.0)]
        assert far == pytest.approx(near, abs=1e-14), k
    assert np.all(parts[0].points[:, 0] == geo.hinge_x)     # panel 1 in the plane x = hinge_x
    assert parts[0].points[:, 2].max() == 0.0 and parts[0].points[:, 2].min() == -a
    z = [geo.stowed_hinge(k)[2] for k in range(1, n + 1)]
    assert np.all(np.diff(z) < 0)               # the stack descends from P, panel 2 on top
    with pytest.raises(ValueError, match="stowed must be one of") as err:
        meshes.FoldedArray(stowed="face")
    assert "\n" not in str(err.value)
