"""Shadowing: the coefficient c_s of the solar flux (Eq. 36) from the deformed geometry.

c_s at a Q1 node of ``ThermalPlate.shadow`` is the lit fraction of the node's footprint:

    c_s = 1 - A_shadow / A,

A the area of the footprint projected on the plane normal to the rays s (the area weighted
by the cosine of incidence, i.e. by the absorbed flux xi S0 dA of Eqs. 36-37), A_shadow its
part whose ray toward the sun, y - t s (t > 0), meets an occluder. Geometry:

- a panel's deformed surface is the Q1 interpolant of its mid-surface (the BFS value DOFs r
  at the cell corners), each cell drawn as the 4 triangles of the fan around its centre
  c = (r_0 + r_1 + r_2 + r_3)/4;
- node i of a cell owns the quarter [r_i, (r_i + r_a)/2, c, (r_i + r_b)/2] of the cell (a, b
  its neighbours), two triangles split at r_i - c; its footprint is the union of its
  quarters in the cells around it (the area that int phi_i dA lumps on the node);
- occluders: every other panel (a panel does not shadow itself: self-shadowing of a curled
  panel is neglected) and rigid boxes, axis-aligned in a body frame, [lo, hi] (m), posed by
  r_c, A(theta), through their faces toward the sun (which tile the box's projection once).

Areas are exact for these triangles: a receiver triangle is clipped (convex polygon clipping)
by the three edges of an occluder triangle and by the line where the occluder's height along
-s equals the receiver's. The shadow of one occluder on a receiver triangle is the sum over
its triangles (capped at the triangle's area where a folded panel overlaps itself); of
several occluders the largest counts (exact when their shadows nest, as in a stowed stack;
otherwise A_shadow is a lower bound). So c_s is a continuous function of the positions:
moving an occluder edge by d changes c_s by at most d times the footprint's longest chord
over its area (d / h for an edge along the grid lines of a square grid of spacing h, at most
2 sqrt(2) d / h), never by a whole node; a node exactly under an occluder's edge is no knife
edge. On a
flat plate of parallelogram cells, the integral of the Q1 field, int (1 - c_s) dA, equals the
shadowed area exactly (the footprint area is the integral of the node's basis function).

``ShadowCaster.update()`` evaluates the configuration currently in the plates' r: call it
after each accepted step, so a step uses the shadow of the previous one (one-step lag; the
heat load at t_n and t_{n+1} of the theta-method share that c_s). No local error estimate
sees that lag, so the adaptive step asks ``next_step()``: the step over which c_s, changing
at the last step's largest rate at a node, changes by ``max_change`` (default
:data:`MAX_CHANGE`, what the deployment's fixed 0.05 s step gives while a shadow's edge
sweeps over a panel; docs/benchmarks.md). Every rank computes the
footprint areas of its owned cells against all occluder triangles (gathered to all ranks and
sorted by their cells' material coordinates, so their set and order do not depend on the
partition); the per-node sums are completed over the ranks (ghost reverse scatter) and the
owners' values copied to the ghosts.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from . import compat, profiling
from .elements import vertex_dofs

MAX_CHANGE = 0.04   # largest change of c_s at a node in one adaptive step
_FAN = np.array([[0, 1], [1, 3], [3, 2], [2, 0]])           # cell boundary edges, cyclic
_QUARTER = np.array([[0, 1, 2], [1, 3, 0], [2, 0, 3], [3, 2, 1]])  # node i, neighbours a, b


def _basis(s: np.ndarray):
    s = s / np.linalg.norm(s)
    t = np.eye(3)[int(np.argmin(np.abs(s)))]
    e1 = np.cross(s, t)
    e1 /= np.linalg.norm(e1)
    return s, e1, np.cross(s, e1)


def polygon_area(poly: np.ndarray) -> np.ndarray:
    """Signed (counter-clockwise positive) areas of polygons (n, k, >=2) by the shoelace sum."""
    x, y = poly[..., 0], poly[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def clip(poly: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """Convex polygons (n, k, d) cut to the half-spaces plane[:, :d] . x + plane[:, d] >= 0.

    Sutherland-Hodgman on padded arrays: short polygons repeat their last vertex (zero-length
    edges change neither areas nor later cuts); an empty result is all zeros. The new
    vertices move continuously with the data, so the areas of clipped polygons do too.
    """
    n, k, d = poly.shape
    f = (poly @ plane[:, :d, None])[..., 0] + plane[:, d:]
    inside = f >= 0.0
    cuts = np.nonzero(~np.all(inside, axis=1))[0]      # the others pass through unchanged
    p, f, inside = poly[cuts], f[cuts], inside[cuts]
    q, fq = np.roll(p, -1, axis=1), np.roll(f, -1, axis=1)
    crossing = inside != (fq >= 0.0)
    w = np.where(crossing, f / np.where(crossing, f - fq, 1.0), 0.0)
    cut = p + w[..., None] * (q - p)
    # per edge: its start if inside (else the entry point), then the exit point
    out = np.stack([np.where(inside[..., None], p, cut), cut], axis=2).reshape(-1, 2 * k, d)
    valid = np.stack([inside | crossing, inside & crossing], axis=2).reshape(-1, 2 * k)
    count = np.full(n, k)
    count[cuts] = valid.sum(axis=1)
    kmax = max(int(count.max(initial=0)), 1)
    r, c = np.nonzero(valid)
    res = np.zeros((n, max(kmax, k), d))
    res[:, :k] = poly
    res[cuts] = 0.0
    res[cuts[r], np.cumsum(valid, axis=1)[r, c] - 1] = out[r, c]
    last = np.minimum(np.arange(kmax)[None], np.maximum(count - 1, 0)[:, None])
    return res[np.arange(n)[:, None], last]


def shadowed_areas(rec: np.ndarray, occ: np.ndarray) -> np.ndarray:
    """Projected areas of the parts of receiver triangles rec[i] (n, 3, 3) below occluder
    triangles occ[i] (n, 3, 3), paired row by row. Coordinates (u, v, h): the projection on
    the plane normal to the rays and the height toward the sun."""
    o = rec.mean(axis=1, keepdims=True)          # local origin, for round-off
    a, b = rec - o, occ - o
    bu = b[..., :2]
    e = np.roll(bu, -1, axis=1) - bu             # occluder edges b_i -> b_{i+1}
    area2 = e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0]
    sg = np.where(area2 >= 0.0, 1.0, -1.0)
    # line cross(e_i, y - b_i) through edge i: (-e_v, e_u) . y + (e_v b_u - e_u b_v)
    lines = np.stack([-e[..., 1], e[..., 0], np.zeros(e.shape[:2]),
                      e[..., 1] * bu[..., 0] - e[..., 0] * bu[..., 1]], axis=2)   # (n, 3, 4)
    # above the receiver: 2 area_B (h_B(y) - h_A) >= 0 with h_B(y) = sum_i h_i cross_i(y) /
    # 2 area_B, cross_i(y) = cross(e_{i+1}, y - b_{i+1}) the line of the edge opposite b_i
    above = (b[:, None, :, 2] @ np.roll(lines, -1, axis=1))[:, 0]
    above[:, 2] = -area2
    planes = np.concatenate([lines, above[:, None]], axis=1) * sg[:, None, None]   # (n, 4, 4)
    f = planes[..., :3] @ a.transpose(0, 2, 1) + planes[..., 3:]                   # (n, 4, 3)
    full = np.all(f >= 0.0, axis=(1, 2))
    # no area in common when the receiver lies on the far side of an occluder's line or
    # the occluder on the far side of a receiver edge (separating lines of two triangles)
    ea = np.roll(a[..., :2], -1, axis=1) - a[..., :2]
    ga = (ea[:, None, :, 0] * (bu[:, :, None, 1] - a[:, None, :, 1])
          - ea[:, None, :, 1] * (bu[:, :, None, 0] - a[:, None, :, 0]))          # (n, 3 b, 3 e)
    ga *= np.where(polygon_area(a) >= 0.0, 1.0, -1.0)[:, None, None]
    apart = np.any(np.all(f <= 0.0, axis=2), axis=1) | np.any(np.all(ga <= 0.0, axis=1), axis=1)
    some = ~full & ~apart
    out = np.where(full & ~apart, np.abs(polygon_area(a)), 0.0)
    poly = a[some]
    for p in range(4):
        poly = clip(poly, planes[some, p])
    out[some] = np.abs(polygon_area(poly))
    return out


def box_triangles(center: np.ndarray, rotation: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                  to_sun: np.ndarray) -> np.ndarray:
    """Triangles (m, 3, 3) of the faces of the box [lo, hi] (body frame, posed x = r_c + A x_b)
    whose outward normal points toward the sun: they cover its projection once."""
    tris = []
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        for side, sign in ((0, -1.0), (1, 1.0)):
            if sign * (rotation[:, axis] @ to_sun) <= 0.0:
                continue
            quad = []
            for bits in ((0, 0), (1, 0), (1, 1), (0, 1)):
                x = np.array(lo, float)
                x[axis] = (lo, hi)[side][axis]
                for k, bit in zip(others, bits):
                    x[k] = (lo, hi)[bit][k]
                quad.append(center + rotation @ x)
            tris += [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]]
    return np.array(tris, dtype=float).reshape(-1, 3, 3)


class _Receiver:
    """Q1 nodes of one ThermalPlate's c_s, its owned cells' corners and their footprints."""

    def __init__(self, thermal) -> None:
        plate = thermal.plate
        self.thermal, self.plate = thermal, plate
        msh = plate.mesh
        tdim = msh.topology.dim
        compat.create_connectivity(msh, tdim, 0)
        c2v = compat.adjacency_array(msh.topology.connectivity(tdim, 0))
        S = thermal.shadow.function_space
        q1 = compat.cell_dofs_array(S)
        n = len(thermal.shadow.x.array)
        vert = np.full(n, -1, dtype=np.int32)
        vert[q1[:, :4].ravel()] = c2v[:len(q1), :4].ravel()
        perm, _ = plate.frame.to_ancf()
        self.blocks = vertex_dofs(plate.V, vert)[:, perm[0]]   # value block of each Q1 dof
        nc = msh.topology.index_map(tdim).size_local
        vb = vertex_dofs(plate.V, np.arange(msh.topology.index_map(0).size_local +
                                            msh.topology.index_map(0).num_ghosts,
                                            dtype=np.int32))[:, perm[0]]
        self.cell_blocks = vb[c2v[:nc, :4]]          # (cells, 4): (0,0), (1,0), (0,1), (1,1)
        self.cell_nodes = q1[:nc, :4]                # Q1 dofs at the same corners
        X = S.tabulate_dof_coordinates()[self.cell_nodes]
        # partition-independent cell key: its corners' material coordinates, order-free
        self.cell_keys = np.sort(X[..., :2], axis=1).sum(axis=1)
        self.sums = [fem.Function(S), fem.Function(S)]   # shadowed, total footprint area

    def nodes(self) -> np.ndarray:
        return self.plate.r.x.array.reshape(-1, 3)[self.blocks]

    def corners(self) -> tuple[np.ndarray, np.ndarray]:
        """(cells, 4, 3) deformed corner positions of the owned cells, and their centres."""
        p = self.plate.r.x.array.reshape(-1, 3)[self.cell_blocks]
        return p, p.mean(axis=1)

    def occluder_triangles(self) -> tuple[np.ndarray, np.ndarray]:
        """Owned cells' fan triangles (cells, 4, 3, 3) and the cells' keys."""
        p, c = self.corners()
        tri = np.stack([p[:, _FAN[:, 0]], p[:, _FAN[:, 1]],
                        np.repeat(c[:, None], 4, axis=1)], axis=2)
        return tri, self.cell_keys

    def footprint_triangles(self) -> np.ndarray:
        """(cells, 4 nodes, 2, 3, 3): the two triangles of each corner node's quarter."""
        p, c = self.corners()
        i, a, b = (p[:, _QUARTER[:, k]] for k in range(3))
        ma, mb = 0.5 * (i + a), 0.5 * (i + b)
        cc = np.repeat(c[:, None], 4, axis=1)
        return np.stack([np.stack([i, ma, cc], axis=2), np.stack([i, cc, mb], axis=2)], axis=2)

    def set(self, shadowed: np.ndarray, area: np.ndarray, tiny: float) -> None:
        """c_s = 1 - shadowed / area from the owned cells' quarters (cells, 4) (collective)."""
        n = len(self.sums[0].x.array)
        for f, v in zip(self.sums, (shadowed, area)):
            f.x.array[:] = np.bincount(self.cell_nodes.ravel(), weights=v.ravel(), minlength=n)
            vec = compat.petsc_vec(f)
            vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            vec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        s, a = (f.x.array for f in self.sums)
        self.thermal.shadow.x.array[:] = np.clip(1.0 - s / np.maximum(a, tiny), 0.0, 1.0)


class ShadowCaster:
    """Sets ``thermal.shadow`` (c_s) of every ThermalPlate from the current configuration.

    ``boxes``: (RigidBody, lo, hi) blocks in the body frame (e.g. the satellite, +-1 m).
    ``sun``: ray direction s (default: the first plate's ``Sun.direction``).
    ``max_change``: the change of c_s at a node that ``next_step`` allows in one step.
    """

    def __init__(self, thermals: Sequence, boxes: Sequence = (), sun: np.ndarray | None = None,
                 max_change: float = MAX_CHANGE) -> None:
        th = [t for t in thermals if t.enabled]
        if not th:
            raise ValueError("ShadowCaster needs at least one ThermalPlate with temperatures")
        if not 0.0 < max_change <= 1.0:
            raise ValueError(f"the largest change of c_s in a step must lie in (0, 1], got "
                             f"{max_change!r}")
        self.max_change = float(max_change)
        self.t = np.nan      # time of the last update
        self.rate = 0.0      # largest |d c_s / dt| at a node over the last step (1/s)
        self.receivers = [_Receiver(t) for t in th]
        s = np.asarray(th[0].sun.direction if sun is None else sun, float)
        if not np.linalg.norm(s) > 0:
            raise ValueError(f"sun direction must be nonzero, got {sun!r}")
        self.s, self.e1, self.e2 = _basis(s)
        self.frame = np.stack([self.e1, self.e2, -self.s])   # x -> (u, v, height to the sun)
        self.boxes = [(b, np.asarray(lo, float), np.asarray(hi, float)) for b, lo, hi in boxes]
        self.comm = th[0].plate.mesh.comm
        size = max(float(np.ptp(r.nodes(), axis=0).max()) if len(r.nodes()) else 0.0
                   for r in self.receivers)
        size = max(self.comm.allreduce(size, op=MPI.MAX), 1.0)
        self.tiny = 1e-12 * size ** 2    # a footprint seen edge-on: c_s -> 1 as its A -> 0

    def _panel_occluders(self) -> list[np.ndarray]:
        """Every panel's fan triangles in (u, v, h), the same set and order on every rank."""
        out = []
        for rec in self.receivers:
            tri, key = rec.occluder_triangles()
            if self.comm.size > 1:
                parts = self.comm.allgather((tri, key))
                tri = np.concatenate([t for t, _ in parts])
                key = np.concatenate([k for _, k in parts])
            order = np.lexsort((key[:, 1], key[:, 0]))
            out.append(tri[order].reshape(-1, 3, 3) @ self.frame.T)
        return out

    def after_step(self, t: float) -> None:
        """c_s of the next step from this accepted step (a one-step lag; Model role), and the
        rate at which it changed since the last update."""
        before = [rec.thermal.shadow.x.array.copy() for rec in self.receivers]
        self.update()
        change = max((float(np.abs(rec.thermal.shadow.x.array - b).max(initial=0.0))
                      for rec, b in zip(self.receivers, before)), default=0.0)
        change = self.comm.allreduce(change, op=MPI.MAX)
        self.rate = change / (t - self.t) if t > self.t else 0.0
        self.t = t

    def next_step(self) -> float:
        """The step after which c_s, changing at the last step's rate, has moved by
        ``max_change`` at a node (inf while it is at rest; Model role, adaptive steps)."""
        return self.max_change / self.rate if self.rate > 0.0 else np.inf

    def state(self) -> dict[str, np.ndarray]:
        """c_s of every receiving plate and its last rate (checkpoint: the after-step work
        keeps them)."""
        out = {f"f{k}": rec.thermal.shadow.x.array for k, rec in enumerate(self.receivers)}
        return {**out, "t_rate": np.array([self.t, self.rate])}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`state`."""
        for k, rec in enumerate(self.receivers):
            rec.thermal.shadow.x.array[:] = state[f"f{k}"]
        self.t, self.rate = (float(v) for v in state["t_rate"])

    def update(self) -> None:
        """Recompute c_s on every plate (collective)."""
        with profiling.timed("shadow"):
            occ = self._panel_occluders() + [
                box_triangles(b.q[:3], b.rotation(), lo, hi, -self.s) @ self.frame.T
                for b, lo, hi in self.boxes]
            owner = np.concatenate([np.full(len(t), j) for j, t in enumerate(occ)])
            occ = np.concatenate(occ)
            subs = [r.footprint_triangles() @ self.frame.T for r in self.receivers]
            flat = np.concatenate([s.reshape(-1, 3, 3) for s in subs])
            rid = np.concatenate([np.full(s.size // 9, k) for k, s in enumerate(subs)])
            area = np.abs(polygon_area(flat))
            i, j = _pairs(flat, occ, rid, owner)
            n_occ = int(owner.max(initial=-1)) + 1
            per = np.bincount(i * n_occ + owner[j], shadowed_areas(flat[i], occ[j]),
                              minlength=len(flat) * n_occ).reshape(len(flat), n_occ)
            shadow = np.minimum(per, area[:, None]).max(axis=1, initial=0.0)
            start = 0
            for rec, s in zip(self.receivers, subs):
                m = s.size // 9
                rec.set(shadow[start:start + m].reshape(s.shape[:3]).sum(axis=2),
                        area[start:start + m].reshape(s.shape[:3]).sum(axis=2), self.tiny)
                start += m


def _pairs(rec: np.ndarray, occ: np.ndarray, rid: np.ndarray, owner: np.ndarray,
           group: tuple[int, int] = (8, 4), chunk: int = 1 << 22) -> tuple[np.ndarray, np.ndarray]:
    """(receiver, occluder) triangle pairs whose bounding boxes in the plane overlap, with the
    occluder not below the receiver and not the receiver's own plate, in row-major order.

    The boxes are tested first between groups of ``group`` consecutive triangles (a cell's
    footprints, a cell's fan), then member by member within the groups that pass: a group's
    box holds its members', so no pair is lost. Receiver groups go in chunks of about
    ``chunk`` member pairs (memory)."""
    if not len(rec) or not len(occ):
        return np.zeros(0, int), np.zeros(0, int)
    rlo, rhi = rec.min(axis=1), rec.max(axis=1)
    olo, ohi = occ.min(axis=1), occ.max(axis=1)

    def near(lo, hi, olo, ohi):
        return (np.all((olo[..., :2] <= hi[..., :2]) & (ohi[..., :2] >= lo[..., :2]), axis=-1)
                & (ohi[..., 2] >= lo[..., 2]))

    def grouped(lo, hi, who, g, mixed):
        """Boxes of the groups, and their plate (``mixed`` if not one)."""
        pad = -len(lo) % g
        lo, hi, who = (np.concatenate([x, np.repeat(x[-1:], pad, axis=0)]) for x in (lo, hi, who))
        who = who.reshape(-1, g)
        one = np.where(np.all(who == who[:, :1], axis=1), who[:, 0], mixed)
        return lo.reshape(-1, g, 3).min(axis=1), hi.reshape(-1, g, 3).max(axis=1), one

    gr, go = group
    rglo, rghi, rgid = grouped(rlo, rhi, rid, gr, -1)
    oglo, oghi, ogid = grouped(olo, ohi, owner, go, -2)
    step = max(1, chunk // (len(oglo) * gr * go))
    out_i, out_j = [], []
    for s in range(0, len(rglo), step):
        sl = slice(s, s + step)
        a, b = np.nonzero(near(rglo[sl, None], rghi[sl, None], oglo[None], oghi[None])
                          & (ogid[None] != rgid[sl, None]))
        i = ((a[:, None, None] + s) * gr + np.arange(gr)[None, :, None]).repeat(go, axis=2).ravel()
        j = (b[:, None, None] * go + np.arange(go)[None, None, :]).repeat(gr, axis=1).ravel()
        keep = (i < len(rec)) & (j < len(occ))
        i, j = i[keep], j[keep]
        keep = near(rlo[i], rhi[i], olo[j], ohi[j]) & (owner[j] != rid[i])
        i, j = i[keep], j[keep]
        order = np.argsort(i * len(occ) + j, kind="stable")
        out_i.append(i[order])
        out_j.append(j[order])
    return np.concatenate(out_i), np.concatenate(out_j)
