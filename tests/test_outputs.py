"""fields.xdmf: what it holds (displacement from the reference configuration, closed-form
states), that meshio, pyvista/VTK and an XDMF 3 check read it, that serial and 2 ranks
write the same file, that a SIGKILLed run leaves every time written so far readable, and
that FFCx's compiler lines stay off the console below DEBUG.

Run as ``python tests/test_outputs.py OUT`` it writes the two-plate scene into OUT (the
2-rank half of the serial = MPI test).
"""
from __future__ import annotations

import logging
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import meshio
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from conftest import MPIRUN_VARS
from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.elements import hermite_interpolate, vertex_dofs
from rftc_fem.io import FieldsXDMF
from rftc_fem.plate import Plate, rectangle
from rftc_fem.script_runs import child_env

ROOT = Path(__file__).resolve().parents[1]
MAT = PlateMaterial(E=7.0e4, nu=0.3, rho=2.7e3, thickness=0.01)
LENGTH, WIDTH, NX, NY = 1.0, 0.5, 4, 2
OFFSET = np.array([1.0, -0.5, 0.0])       # plate b placed as a deployment panel is
SHIFT = np.array([0.3, -0.2, 0.1])        # rigid translation of plate a at t = 0.5
ANGLE = 0.4                               # rigid rotation of plate b about z at t = 0.5
STRETCH = 1e-3                            # equibiaxial stretch of plate a at t = 1
TIMES = (0.0, 0.5, 1.0)


def _rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _scene(comm: MPI.Comm):
    """Plate a flat at the origin with a UFL scalar; plate b placed by OFFSET with a DG0
    field (the x of each cell's centre in material coordinates)."""
    a = Plate(rectangle(comm, LENGTH, WIDTH, NX, NY), MAT, name="a")
    b = Plate(rectangle(comm, LENGTH, WIDTH, NX, NY), MAT, name="b",
              initial=lambda X: ufl.as_vector([X[0] + OFFSET[0], X[1] + OFFSET[1], OFFSET[2]]))
    Xa = ufl.SpatialCoordinate(a.mesh)
    p = fem.Function(compat.dg0_space(b.mesh))
    p.interpolate(compat.expression(ufl.SpatialCoordinate(b.mesh)[0],
                                    compat.interpolation_points(p.function_space)))
    return a, b, {"a": {"T0": Xa[0] + 2.0 * Xa[1]}, "b": {"pressure": p}}


def _move(a: Plate, b: Plate, t: float) -> None:
    """The state at time t: rest, then translated a and rotated b, then stretched a."""
    Q = ufl.as_matrix(_rotation(ANGLE).tolist())
    if t == 0.5:
        a.r.x.array[:] = a.R.x.array
        a.r.x.array.reshape(-1, 3)[value_blocks(a)] += SHIFT
        hermite_interpolate(b.r, b.frame, lambda X: Q * ufl.as_vector(
            [X[0] + OFFSET[0], X[1] + OFFSET[1], OFFSET[2]]))
    elif t == 1.0:
        hermite_interpolate(a.r, a.frame, lambda X: (1.0 + STRETCH) * ufl.as_vector(
            [X[0], X[1], 0.0]))


def value_blocks(plate: Plate) -> np.ndarray:
    """Block index of the position value r at every local vertex (BFS DOF layout)."""
    perm, _ = plate.frame.to_ancf()
    n = plate.mesh.topology.index_map(0).size_local + plate.mesh.topology.index_map(0).num_ghosts
    return vertex_dofs(plate.V, np.arange(n, dtype=np.int32))[:, perm[0]]


def write_scene(out: Path, comm: MPI.Comm = MPI.COMM_WORLD, record=None) -> None:
    """Write the two-plate scene at TIMES into out/fields.xdmf; ``record(plates)`` is
    called after each write."""
    a, b, scalars = _scene(comm)
    fields = FieldsXDMF(Path(out) / "fields.xdmf", [a, b], scalars, comm)
    for t in TIMES:
        _move(a, b, t)
        fields.write(t)
        if record is not None:
            record((a, b))


def _read_meshio(path: Path):
    with meshio.xdmf.TimeSeriesReader(path) as reader:
        points, cells = reader.read_points_cells()
        steps = [reader.read_data(k) for k in range(reader.num_steps)]
    return points, cells, steps


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The scene written serially; the BFS value DOFs of r per plate and time for checks."""
    if MPI.COMM_WORLD.size > 1:
        pytest.skip("serial fixture")
    out = tmp_path_factory.mktemp("fields")
    dofs = []

    def record(plates):
        dofs.append([(p.vertex_coordinates(np.arange(len(value_blocks(p)), dtype=np.int32)),
                      p.r.x.array.reshape(-1, 3)[value_blocks(p)].copy(), p.name)
                     for p in plates])

    write_scene(out, record=record)
    return out, dofs


def test_meshio_reads_every_array_at_every_time_with_closed_form_values(written):
    out, _ = written
    points, cells, steps = _read_meshio(out / "fields.xdmf")
    assert [c.type for c in cells] == ["quad"]
    quads = cells[0].data
    nn, nc = (NX + 1) * (NY + 1), NX * NY
    assert points.shape == (2 * nn, 3) and quads.shape == (2 * nc, 4)
    assert [s[0] for s in steps] == list(TIMES)
    # the geometry is the reference configuration in the global frame: the material grid
    # of plate a, and the same grid moved by OFFSET for plate b
    grid = np.array([[i * LENGTH / NX, j * WIDTH / NY, 0.0]
                     for j in range(NY + 1) for i in range(NX + 1)])
    plate = steps[0][2]["plate"][0]
    node_plate = np.zeros(len(points), dtype=int)
    node_plate[quads.ravel()] = np.repeat(plate, 4)
    for k, shift in ((1, 0.0), (2, OFFSET)):
        P = points[node_plate == k] - shift
        assert np.abs(P[np.lexsort((P[:, 0], P[:, 1]))] - grid).max() < 1e-14
    assert np.sum(plate == 1) == np.sum(plate == 2) == nc
    on_a, on_b = node_plate == 1, node_plate == 2
    E, nu = MAT.E, MAT.nu
    eps = 0.5 * ((1.0 + STRETCH)**2 - 1.0)
    for t, nodal, cellwise in steps:
        assert set(nodal) == {"displacement", "von_mises_top", "von_mises_bottom", "T0"}
        assert set(cellwise) == {"plate", "pressure"}
        u = nodal["displacement"]
        if t == 0.0:   # at rest: zero (not the placement offset)
            assert np.abs(u).max() == 0.0
        if t >= 0.5:   # b rotated rigidly about z: x + u = Q x
            assert np.abs(points[on_b] + u[on_b] - points[on_b] @ _rotation(ANGLE).T).max() < 1e-13
        if t == 0.5:
            assert np.abs(u[on_a] - SHIFT).max() < 1e-14
        for face in ("von_mises_top", "von_mises_bottom"):
            vm = nodal[face]
            assert np.abs(vm[on_b]).max() < 1e-9 * E          # rigid motion: no stress
            if t == 1.0:  # equibiaxial Green strain eps: sigma = E eps / (1 - nu) = von Mises
                assert np.abs(vm[on_a] / (E * eps / (1.0 - nu)) - 1.0).max() < 1e-9
                assert np.abs(u[on_a] - STRETCH * points[on_a]).max() < 1e-14
            else:
                assert np.abs(vm[on_a]).max() < 1e-9 * E
        T0 = nodal["T0"]
        assert np.abs(T0[on_a] - (points[on_a, 0] + 2.0 * points[on_a, 1])).max() < 1e-13
        assert np.all(np.isnan(T0[on_b]))   # a field plate b does not have
        p = cellwise["pressure"][0]
        centre_x = points[quads].mean(axis=1)[:, 0] - OFFSET[0]
        assert np.abs(p[plate == 2] - centre_x[plate == 2]).max() < 1e-13
        assert np.all(np.isnan(p[plate == 1]))


def test_reference_plus_displacement_is_r_at_the_nodes(written):
    """Against the BFS value DOFs of r (not the Q1 interpolation the writer uses)."""
    out, dofs = written
    points, cells, steps = _read_meshio(out / "fields.xdmf")
    plate = steps[0][2]["plate"][0]
    node_plate = np.zeros(len(points), dtype=int)
    node_plate[cells[0].data.ravel()] = np.repeat(plate, 4)
    for (t, nodal, _), per_plate in zip(steps, dofs):
        for k, (X, r_nodes, name) in enumerate(per_plate, start=1):
            # file nodes of plate k: material coordinates = reference position - placement
            mine = np.flatnonzero(node_plate == k)
            mat = points[mine, :2] - (OFFSET[:2] if name == "b" else 0.0)
            current = (points[mine] + nodal["displacement"][mine])[np.lexsort(mat.T)]
            assert np.abs(current - r_nodes[np.lexsort(X.T)]).max() < 1e-13, (t, name)


def test_pyvista_reads_every_array_at_every_time(written):
    """pyvista's XdmfReader is VTK's vtkXdmfReader, the reader ParaView ships."""
    pv = pytest.importorskip("pyvista")
    out, _ = written
    points, cells, steps = _read_meshio(out / "fields.xdmf")
    reader = pv.XdmfReader(str(out / "fields.xdmf"))
    assert reader.time_values == list(TIMES)
    for t, nodal, cellwise in steps:
        reader.set_active_time_value(t)
        grid = reader.read()
        assert grid.n_points == len(points) and grid.n_cells == len(cells[0].data)
        assert np.abs(np.asarray(grid.points) - points).max() < 1e-14
        for name, v in nodal.items():
            np.testing.assert_array_equal(np.asarray(grid.point_data[name]), v)
        for name, v in cellwise.items():
            np.testing.assert_array_equal(np.asarray(grid.cell_data[name]), v[0])
        warped = grid.warp_by_vector("displacement")  # ParaView's Warp By Vector
        assert np.abs(np.asarray(warped.points) - (points + nodal["displacement"])).max() < 1e-14


def test_fields_xdmf_is_valid_xdmf3_with_every_data_item_present(written):
    """What ParaView's XDMF 3 reader relies on: the XDMF 3 model (one Domain, a temporal
    collection of uniform grids with Time, Topology, Geometry, Attributes), every DataItem's
    HDF5 dataset present with the declared dimensions and number type."""
    out, _ = written
    root = ET.parse(out / "fields.xdmf").getroot()
    assert root.tag == "Xdmf" and root.get("Version") == "3.0"
    (domain,) = list(root)
    collection = [g for g in domain if g.tag == "Grid"]
    assert len(collection) == 1 and collection[0].get("CollectionType") == "Temporal"
    assert [e.get("Value") for e in domain if e.tag == "Information"] == ["a b"]
    grids = list(collection[0])
    assert len(grids) == len(TIMES)
    for g in grids:
        assert g.get("GridType") == "Uniform"
        assert [c.tag for c in g][:3] == ["Time", "Topology", "Geometry"]
        assert g.find("Topology").get("TopologyType") == "Quadrilateral"
        assert g.find("Geometry").get("GeometryType") == "XYZ"
        for item in g.iter("DataItem"):
            assert item.get("Format") == "HDF"
            file, key = item.text.split(":")
            with h5py.File(out / file, "r") as f:
                data = f[key]
                assert list(data.shape) == [int(d) for d in item.get("Dimensions").split()]
                assert data.dtype.kind == {"Float": "f", "Int": "i"}[item.get("NumberType")]
                assert data.dtype.itemsize == int(item.get("Precision"))


@pytest.mark.mpi
def test_serial_and_two_ranks_write_the_same_file(written, tmp_path):
    out, _ = written
    env = child_env(**MPIRUN_VARS)
    subprocess.run(["mpirun", "-n", "2", sys.executable, "-m", "mpi4py", __file__,
                    str(tmp_path)], cwd=ROOT, env=env, check=True, capture_output=True,
                   timeout=600)
    ps, cs, ss = _read_meshio(out / "fields.xdmf")
    pp, cp, sp = _read_meshio(tmp_path / "fields.xdmf")
    np.testing.assert_array_equal(ps, pp)          # nodes sorted by material coordinates
    np.testing.assert_array_equal(cs[0].data, cp[0].data)
    for (ts, ns, cws), (tp, np_, cwp) in zip(ss, sp):
        assert ts == tp
        for name in ns:
            np.testing.assert_allclose(np_[name], ns[name], rtol=1e-12, atol=1e-12 * MAT.E)
        for name in cws:
            np.testing.assert_allclose(cwp[name][0], cws[name][0], rtol=1e-12)


def test_killed_run_keeps_every_written_time_and_prints_no_compiler_lines(tmp_path):
    """SIGKILL a scene after some output times: fields.xdmf then lists only times whose
    data is complete, and meshio reads them all. The run compiles every form afresh (an
    empty JIT cache) at the default log level, and no gcc line reaches the console."""
    env = child_env(XDG_CACHE_HOME=str(tmp_path / "cache"))
    out = tmp_path / "run"
    script = ROOT / "scripts" / "checks" / "heavy_cantilever.py"
    proc = subprocess.Popen([sys.executable, str(script), "--quick", "--t-end", "100",
                             "--no-progress", "--out", str(out)],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    xdmf = out / "fields.xdmf"
    deadline = time.time() + 300
    try:
        while time.time() < deadline and proc.poll() is None:
            if xdmf.exists() and xdmf.read_text().count("<Time ") >= 4:
                break
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL, (stdout, stderr)
    assert "gcc" not in stdout and "gcc" not in stderr, stderr[:2000]
    points, cells, steps = _read_meshio(xdmf)
    times = [s[0] for s in steps]
    assert len(times) >= 4
    dt_out = 5 * 0.02  # heavy_cantilever writes every 5 steps of dt = 0.02
    assert np.abs(np.array(times) - dt_out * np.arange(len(times))).max() < 1e-12
    for _, nodal, _ in steps:
        assert nodal["displacement"].shape == points.shape
        assert all(np.all(np.isfinite(v)) for v in nodal.values())
    pv = pytest.importorskip("pyvista")  # and VTK's (ParaView's) reader sees the same times
    reader = pv.XdmfReader(str(xdmf))
    assert reader.time_values == times
    reader.set_active_time_value(times[-1])
    np.testing.assert_array_equal(np.asarray(reader.read().point_data["displacement"]),
                                  steps[-1][1]["displacement"])


def test_compiler_lines_are_logged_at_debug_only(tmp_path, caplog):
    """The positive control of the console test: a fresh compile at DEBUG does log gcc's
    command lines (so their absence above is the filter, not a cache hit). DOLFINx 0.9's
    build (Debian 13) logs no command lines at any level: there only their absence counts."""
    msh = rectangle(MPI.COMM_SELF, 1.0, 1.0, 1, 1)
    V = compat.function_space(msh, compat.lagrange_element(msh, 1))
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    logs_commands = compat.DOLFINX_VERSION < (0, 8)
    for level, expect in ((logging.WARNING, False), (logging.DEBUG, logs_commands)):
        caplog.clear()
        caplog.set_level(level)
        compat.form(u * v * ufl.dx, jit={"cache_dir": str(tmp_path / str(level))})
        assert any("gcc" in r.getMessage() for r in caplog.records) == expect, level


if __name__ == "__main__":
    write_scene(Path(sys.argv[1]))
