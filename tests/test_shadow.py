"""Shadowing c_s (rftc_fem/shadow.py): the lit fraction of each Q1 node's footprint.

On the flat lower panel (normal to z) of an n x n grid of spacing h, node x's footprint is
the rectangle [x - h/2, x + h/2] x [y - h/2, y + h/2] cut to the plate. Under an occluder
whose shadow is {x > e} (full width in y), the covered part of a footprint is its x-interval
beyond e, so with I = [x - h/2, x + h/2] ∩ [0, 1], c_s = 1 - |I ∩ (e, inf)| / |I| (the
y-extent cancels), and int (1 - c_s) dA = sum_i (1 - c_i) int phi_i dA = the shadowed
area exactly, because int phi_i dA is the footprint's area on a uniform grid.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import ufl
from mpi4py import MPI

from conftest import MPIRUN_VARS
from forms.heat import ThermalMaterial
from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.plate import Plate, rectangle
from rftc_fem.rigid import RigidBody
from rftc_fem.script_runs import child_env
from rftc_fem.shadow import ShadowCaster, _pairs, box_triangles, polygon_area, shadowed_areas
from rftc_fem.thermal import Sun, ThermalPlate

MAT = PlateMaterial(E=1e9, nu=0.3, rho=10.0, thickness=0.01)
HEAT = ThermalMaterial(1.5, 921.0)
OFFSET = 0.53  # the upper panel covers x > OFFSET of the lower one (off every grid line)


def thermal(plate, sun=Sun(1350.0)):
    return ThermalPlate(plate, HEAT, model="rftc", sun=sun, space="Q1")


def lower_and_upper(n, offset=OFFSET, sun=Sun(1350.0)):
    """c_s of a 1 m panel (n x n) under a 1 m x 1.4 m panel at height 0.1 shifted by offset
    in x (wider in y, so the shadow's only edge is x = offset + 0.1 tan(incidence))."""
    comm = MPI.COMM_WORLD
    low = Plate(rectangle(comm, 1.0, 1.0, n, n), MAT, name="low")
    up = Plate(rectangle(comm, 1.0, 1.4, 3, 3), MAT, name="up",
               initial=lambda X: ufl.as_vector([offset + X[0], X[1] - 0.2, 0.1]))
    tl, tu = thermal(low, sun), thermal(up, sun)
    ShadowCaster([tl, tu]).update()
    return low, tl, tu


def node_x(th):
    return th.shadow.function_space.tabulate_dof_coordinates()[:, 0]


def strip_coverage(x, h, edge):
    """c_s of the module docstring's closed form for the shadow {x > edge}."""
    lo, hi = np.maximum(x - 0.5 * h, 0.0), np.minimum(x + 0.5 * h, 1.0)
    return 1.0 - np.clip(hi - np.maximum(lo, edge), 0.0, None) / (hi - lo)


@pytest.mark.parametrize("n", [8, 16])
def test_coverage_is_the_covered_footprint_fraction(n):
    _, tl, tu = lower_and_upper(n)
    assert np.abs(tl.shadow.x.array - strip_coverage(node_x(tl), 1.0 / n, OFFSET)).max() < 1e-12
    assert np.all(tu.shadow.x.array == 1.0)  # nothing above the upper panel


def test_shadowed_area_is_the_overlap():
    for n in (8, 16, 32):
        low, tl, _ = lower_and_upper(n)
        dark = compat.assemble_scalar(compat.form((1.0 - tl.shadow) * low.dx))
        assert dark == pytest.approx(1.0 - OFFSET, abs=1e-12)


def test_an_edge_moving_across_a_node_changes_c_s_continuously():
    """The occluder's edge at x = 0.5 (a grid line of the 8 x 8 plate) moved by +-d = 1e-12 m:
    the nodes at x = 0.5 lose 2 d / h of their footprint's light, the others nothing (a
    binary c_s would jump by 1 there)."""
    n, d = 8, 1e-12
    h = 1.0 / n
    c = [lower_and_upper(n, 0.5 + s)[1].shadow.x.array.copy() for s in (-d, d)]
    x = node_x(lower_and_upper(n, 0.5)[1])
    on = np.isclose(x, 0.5)
    assert on.sum() == n + 1
    dc = c[1] - c[0]
    assert np.abs(dc[on] - 2 * d / h).max() < 1e-14
    assert np.abs(dc[~on]).max() < 1e-14


def test_inclined_sun_moves_the_shadow():
    """Rays tilted by a in x-z, travelling along +x (sun over the -x side): the ray toward
    the sun from (x, 0) meets the upper panel (height 0.1) at x - 0.1 tan a."""
    a = np.deg2rad(30.0)
    low, tl, _ = lower_and_upper(16, sun=Sun(1350.0, incidence=a))
    edge = OFFSET + 0.1 * np.tan(a)   # the far edge 1 + edge lies beyond the plate
    assert np.abs(tl.shadow.x.array - strip_coverage(node_x(tl), 1 / 16, edge)).max() < 1e-12
    dark = compat.assemble_scalar(compat.form((1.0 - tl.shadow) * low.dx))
    assert dark == pytest.approx(1.0 - edge, abs=1e-12)


def test_box_shadows_the_panel_under_it():
    """A 0.6 m cube rotated 45 deg about z, centred 1 m over (0.5, 0.5): its shadow is the
    rotated 0.6 m square, all on the plate, so int (1 - c_s) dA = 0.36 m^2; nodes whose
    footprint lies inside the square are dark, those farther than the two half-diagonals
    from its centre lit."""
    n = (8, 4)
    plate = Plate(rectangle(MPI.COMM_WORLD, 2.0, 1.0, *n), MAT)
    th = thermal(plate)
    body = RigidBody("box", 1.0, [1.0, 1.0, 1.0], position=(0.5, 0.5, 1.0),
                     angles=(0.0, 0.0, np.pi / 4))
    half, h = 0.3, 0.25
    ShadowCaster([th], boxes=[(body, -half * np.ones(3), half * np.ones(3))]).update()
    dark = compat.assemble_scalar(compat.form((1.0 - th.shadow) * plate.dx))
    assert dark == pytest.approx((2 * half) ** 2, abs=1e-12)
    pts = th.shadow.function_space.tabulate_dof_coordinates()[:, :2]
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    corners = pts[:, None] + 0.5 * h * np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]])
    rel = corners - 0.5
    local = np.stack([c * rel[..., 0] + s * rel[..., 1], -s * rel[..., 0] + c * rel[..., 1]], -1)
    inside = np.all(np.abs(local) <= half, axis=(1, 2))
    far = np.linalg.norm(pts - 0.5, axis=1) > np.sqrt(2) * (half + 0.5 * h)
    assert inside.sum() > 0 and far.sum() > 0
    assert np.all(th.shadow.x.array[inside] == 0.0)
    assert np.all(th.shadow.x.array[far] == 1.0)


def test_shadowed_areas_kernel():
    """Receiver triangle (0,0), (1,0), (0,1) at height 0 (area 1/2) under large occluder
    triangles: flat above -> all of it, flat below -> nothing, the half-plane x < 1/2 ->
    1/2 - 1/8, an occluder inclined through the receiver, height x - 1/2 -> the part x > 1/2,
    area 1/8."""
    rec = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    big = np.array([[-5.0, -5.0], [10.0, -5.0], [-5.0, 10.0]])
    half = np.array([[0.5, -5.0], [0.5, 10.0], [-5.0, 2.5]])   # contains [-1, 0.5] x [-1, 2]

    def lift(tri, height):
        return np.column_stack([tri, height(tri)])

    occ = [lift(big, lambda t: np.ones(3)), lift(big, lambda t: -np.ones(3)),
           lift(half, lambda t: np.ones(3)), lift(big, lambda t: t[:, 0] - 0.5)]
    got = shadowed_areas(np.repeat(rec[None], len(occ), axis=0), np.array(occ))
    assert got == pytest.approx([0.5, 0.0, 0.5 - 0.125, 0.125], abs=1e-14)


def test_pair_search_finds_the_pairs_of_a_test_of_every_pair():
    """The grouped box test returns exactly the pairs that testing every receiver against
    every occluder finds, in row-major order, also with groups cut short at the end,
    groups that mix plates and receivers taken a few groups at a time."""
    rng = np.random.default_rng(5)
    rec = rng.random((61, 3, 3)) * [1.0, 1.0, 0.3] + rng.random((61, 1, 3)) * [3.0, 1.0, 0.2]
    occ = rng.random((29, 3, 3)) * [1.0, 1.0, 0.3] + rng.random((29, 1, 3)) * [3.0, 1.0, 0.2]
    rid = np.repeat([0, 1, 2], [20, 25, 16])
    owner = np.repeat([0, 1, 2, 3], [5, 9, 7, 8])
    want = [(i, j) for i in range(len(rec)) for j in range(len(occ))
            if owner[j] != rid[i]
            and np.all(occ[j, :, :2].min(axis=0) <= rec[i, :, :2].max(axis=0))
            and np.all(occ[j, :, :2].max(axis=0) >= rec[i, :, :2].min(axis=0))
            and occ[j, :, 2].max() >= rec[i, :, 2].min()]
    assert len(want) > 20
    for group, chunk in (((8, 4), 1 << 22), ((1, 1), 1 << 22), ((7, 3), 1 << 22),
                         ((8, 4), 300)):
        i, j = _pairs(rec, occ, rid, owner, group, chunk)
        assert list(zip(i.tolist(), j.tolist())) == want


def test_box_faces_toward_the_sun_cover_its_projection_once():
    """Projected area of an l_x x l_y x l_z box along a unit s: sum_k |s_k| (product of the
    other two sides); the chosen faces' projected triangles add up to it."""
    lo, hi = np.array([-0.5, -1.0, -1.5]), np.array([0.5, 1.0, 1.5])
    size = hi - lo
    for s in (np.array([0.0, 0.0, -1.0]), np.array([0.3, -0.4, -np.sqrt(0.75)])):
        e1 = np.cross(s, [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        frame = np.stack([e1, np.cross(s, e1)])
        tri = box_triangles(np.zeros(3), np.eye(3), lo, hi, -s) @ frame.T
        expected = sum(abs(s[k]) * np.prod(np.delete(size, k)) for k in range(3))
        assert np.abs(polygon_area(tri)).sum() == pytest.approx(expected, rel=1e-14)


def oblique_case() -> dict:
    """c_s under a tilted, rotated upper panel and an oblique sun (edges across cells), and a
    box: every local node's (x, y, c_s), owned and ghost, gathered on rank 0."""
    comm = MPI.COMM_WORLD
    low = Plate(rectangle(comm, 1.0, 1.0, 6, 5), MAT, name="low")
    c, s = np.cos(0.3), np.sin(0.3)
    up = Plate(rectangle(comm, 0.8, 0.7, 3, 3), MAT, name="up",
               initial=lambda X: ufl.as_vector([0.4 + c * X[0] - s * X[1],
                                                0.1 + s * X[0] + c * X[1], 0.2 + 0.1 * X[0]]))
    sun = Sun(1350.0, incidence=0.35, azimuth=0.8)
    tl, tu = thermal(low, sun), thermal(up, sun)
    body = RigidBody("box", 1.0, [1.0, 1.0, 1.0], position=(0.2, 0.7, 0.5), angles=(0.2, 0.0, 0.5))
    ShadowCaster([tl, tu], boxes=[(body, -0.15 * np.ones(3), 0.15 * np.ones(3))]).update()
    x = tl.shadow.function_space.tabulate_dof_coordinates()[:, :2]
    rows = comm.gather(np.column_stack([x, tl.shadow.x.array]).tolist(), root=0)
    return {"rows": sum(rows, [])} if comm.rank == 0 else {}


@pytest.mark.mpi
def test_serial_and_two_ranks_agree_at_every_node(tmp_path):
    """The same c_s at every node on 1 and 2 ranks, the ghosts' equal to their owners'."""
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
        out[ranks] = np.array(json.loads(path.read_text())["rows"])
    serial = {(round(x, 9), round(y, 9)): v for x, y, v in out[1]}
    values = np.array(list(serial.values()))
    assert len(serial) == 7 * 6 and 0.1 < values.mean() < 0.9   # partly shadowed
    assert np.any((values > 0.0) & (values < 1.0))
    assert len(out[2]) > len(serial)                             # ghosts included
    for x, y, v in out[2]:
        assert v == pytest.approx(serial[(round(x, 9), round(y, 9))], abs=1e-14)


if __name__ == "__main__":  # the MPI comparison runs this file as a script
    result = oblique_case()
    if MPI.COMM_WORLD.rank == 0:
        Path(sys.argv[1]).write_text(json.dumps(result))


def test_next_step_from_the_rate_of_the_shadow_edge():
    """ShadowCaster.next_step: the upper panel moved by dx in dt moves the shadow's edge
    across the lower panel's footprints; the largest change of c_s at a node is the closed
    form's (strip_coverage at both edges), the rate that over dt, and the next step the one
    after which c_s moves by max_change at that rate. At rest it is unbounded."""
    n, dx, dt, allowed = 8, 0.02, 0.5, 0.1
    comm = MPI.COMM_WORLD
    low = Plate(rectangle(comm, 1.0, 1.0, n, n), MAT, name="low")
    up, moved = (Plate(rectangle(comm, 1.0, 1.4, 3, 3), MAT, name="up",
                       initial=lambda X, e=e: ufl.as_vector([e + X[0], X[1] - 0.2, 0.1]))
                 for e in (OFFSET, OFFSET + dx))
    tl, tu = thermal(low), thermal(up)
    caster = ShadowCaster([tl, tu], max_change=allowed)
    caster.after_step(0.0)
    assert caster.next_step() == np.inf
    caster.after_step(dt)                      # nothing moved
    assert caster.next_step() == np.inf
    up.r.x.array[:] = moved.r.x.array
    caster.after_step(2 * dt)
    x, h = node_x(tl), 1.0 / n
    change = np.abs(strip_coverage(x, h, OFFSET + dx) - strip_coverage(x, h, OFFSET)).max()
    change = comm.allreduce(change, op=MPI.MAX)
    assert change == pytest.approx(dx / h)     # the edge stays inside one footprint
    assert caster.rate == pytest.approx(change / dt, rel=1e-12)
    assert caster.next_step() == pytest.approx(allowed * dt / change, rel=1e-12)
    with pytest.raises(ValueError, match="change of c_s"):
        ShadowCaster([tl, tu], max_change=0.0)
