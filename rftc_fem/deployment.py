"""Deployment of a folded solar array from a controlled satellite (paper Sec. 7.2, Fig. 20).

One side of the array (the paper analyses one side by symmetry): ``n_panels`` = 4 equal
panels of a = L^P / 4 = 1.25 m x W^P = 1 m, each its own Plate mesh (material x along the
panel, y across), chained by hinges along their y edges; panel 1 is hinged to the
satellite (a 2 m cube, fixed: its motion is controlled) on the face x = 1 m.

Stowed configuration (Fig. 20b, ``meshes.FoldedArray.stowed``): "zigzag", a zig-zag in the
x-z plane with the angle theta_0 between adjacent panels: panel k (k = 0, 1, ...) runs from
hinge point h_k in the direction d_k = (+-cos(theta_0/2), 0, sin(theta_0/2)) (+ for even k);
the hinge points h_0 = A (satellite), h_1 ... h_4 = D (the tip) alternate between the
satellite's hinge line and one panel length out. "face_desc": panel 1 flat against the
satellite face hanging down from A, panels 2-4 the zig-zag descending from P = h_1. Either
way every panel is a rigid rotation of its flat mesh and the map is linear (exact in the
bicubic space). Deployed: all panels flat, h_k = A + k a e_x.

Guide wires (the paper's points B and D): B = h_2 (panels 2|3) and D = h_4 (the tip), at
mid-width, each on the straight line from its stowed to its deployed position. D is driven
along x by d(t) of Eq. (55) (x_D = x_A + d(t), so d(t_3) = L^P is the deployed tip), B
moves freely along its wire: the panel pairs (1, 2) and (3, 4) unfold in turn, as in the
paper. The drive starts at s_0 = x_D(0) - x_A of the geometry: 0 for "zigzag" (the tip on
the hinge line), the paper's 0.25 L^P cos(theta_0/2) for "face_desc" (docs/deployment.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import ufl
from mpi4py import MPI

from forms.contact import ContactLaw
from meshes import FoldedArray

from .contact import Contact, ContactPair, RigidSurface
from .hinges import GuideWire, Hinge, PrescribedDisplacement, body_hinge
from .integrators import AlphaParameters
from .joints import Clamp, RigidBodyTerm
from .model import Model
from .plate import Plate, rectangle
from .probes import PlateProbes
from .rigid import RigidBody
from .shadow import MAX_CHANGE, ShadowCaster
from .simulation import Simulation
from .tables import SEC72
from .thermal import HeatModel, ThermalPlate

DRIVES = {name: tuple(f * t for t in SEC72["drive_times"])
          for name, f in (("basic", 1.0), ("fast", 0.5), ("slow", 1.5))}
"""(t1, t2, t3) of Eq. (55): the paper's basic drive and our fast (times x 0.5) and slow
(x 1.5) variants; all reach the same final displacement L^P before t_e = 200 s (Fig. 27)."""


def drive(t: float, length: float, s0: float, t1: float, t2: float, t3: float) -> float:
    """d(t) of Eq. (55): accelerate for t1, constant speed to t2, decelerate to rest at t3.

    a_d = (L - s0)/(t1 t2) makes it continuous (needs t3 - t2 = t1)."""
    if not (0 < t1 <= t2 < t3 and np.isclose(t3 - t2, t1)):
        raise ValueError(f"drive times must satisfy 0 < t1 <= t2 < t3, t3 - t2 = t1; got "
                         f"{(t1, t2, t3)!r}")
    a = (length - s0) / (t1 * t2)
    if t < 0.0:
        return s0
    if t < t1:
        return 0.5 * a * t * t + s0
    if t < t2:
        return 0.5 * a * t1 * t1 + a * t1 * (t - t1) + s0
    if t < t3:
        return length - 0.5 * a * (t3 - t) ** 2
    return length


@dataclass(frozen=True)
class ArrayGeometry(FoldedArray):
    """Stowed and deployed geometry of one side of the array (``meshes.FoldedArray``) with
    the stowed placement of each panel as a UFL map for the plate's initial configuration."""

    def stowed_map(self, k: int):
        """X -> stowed position of panel k (UFL, exact: a rigid motion of the flat mesh)."""
        h, d, w = self.stowed_hinge(k), self.direction(k), self.width

        def initial(X):
            return ufl.as_vector([h[i] + X[0] * d[i] + (X[1] - 0.5 * w) * (i == 1)
                                  for i in range(3)])
        return initial


@dataclass
class Deployment:
    """The assembled scene."""

    geometry: ArrayGeometry
    panels: list[Plate]
    thermals: list[ThermalPlate]
    satellite: RigidBody
    terms: list
    hinges: list[Clamp | Hinge]
    wires: list[GuideWire]
    drive: PrescribedDisplacement
    simulation: Simulation
    dofs: int
    probe_names: list[str]
    sample: Callable[[], dict[str, float] | None]
    shadow: ShadowCaster | None = None
    switches: dict = field(default_factory=dict)
    contact: Contact | None = None

    def max_hinge_violation(self) -> float:
        return max(h.max_violation() for h in self.hinges)


@dataclass(frozen=True)
class ContactSettings:
    """The contact of Sec. 7.2: STS between adjacent panels and, with ``strs``, STRS of
    panels 1-2 against the satellite (a 2 m box), with ``law`` (Eqs. 20-28; the paper's
    eps_N = eps_T = 1e5 N/m^3, mu_s = mu_d = 0.3), ``points``^2 slave points per cell
    (``strs_points``^2 against the satellite), and the band of width ``hinge_band`` (m,
    None: 1.5 h / sin(theta_0)) along each hinge left out."""

    law: ContactLaw = field(default_factory=lambda: ContactLaw(
        eps_n=SEC72["eps_n"], eps_t=SEC72["eps_t"], mu_s=SEC72["mu_s"], mu_d=SEC72["mu_d"]))
    points: int = 3
    strs_points: int = 5
    hinge_band: float | None = None
    strs: bool = True

    def band(self, geo: ArrayGeometry, thickness: float) -> float:
        """The hinge band (m) of panels of ``thickness`` folded as ``geo``."""
        return 1.5 * thickness / np.sin(geo.theta0) if self.hinge_band is None \
            else self.hinge_band


def _contact(geo: ArrayGeometry, panels: list[Plate], sat_term: RigidBodyTerm,
             settings: ContactSettings, band: float) -> Contact:
    """The Sec. 7.2 contact term: panel k+1 (slave) on panel k (STS) and, with
    ``settings.strs``, panels 1-2 on the satellite (STRS)."""
    law = settings.law
    a = geo.panel_length
    # near a shared hinge the stowed faces are closer than the thickness (gap s sin(theta0) <
    # h for s < h / sin(theta0)); the hinge hardware keeps them apart there, so the slave's
    # band x < band (default 1.5 h / sin(theta0)) along that hinge takes no part in the contact
    pairs = []
    for k in range(len(panels) - 1):
        # side of the slave relative to the master's stowed normal n = d_k x e_y
        n_k = np.cross(geo.direction(k), [0.0, 1.0, 0.0])
        c_k = geo.stowed_hinge(k) + 0.5 * a * geo.direction(k)
        c_s = geo.stowed_hinge(k + 1) + 0.5 * a * geo.direction(k + 1)
        side = 1.0 if (c_s - c_k) @ n_k > 0 else -1.0
        pairs.append(ContactPair(panels[k + 1].name, panels[k].name, law, side=side,
                                 exclude=lambda X: X[:, 0] < band))
    surface = RigidSurface.box(sat_term, half_sizes=(1.0, 1.0, 1.0))
    if settings.strs:
        # panel 1 meets the face where it folds toward it about A, within (h/2)/cos(phi) of
        # the hinge line (phi: its angle to the face normal); 3 x 3 points per cell lie
        # beyond that strip, 5 x 5 sample it (docs/deployment.md)
        pairs += [ContactPair(p.name, surface.name, law, points=settings.strs_points)
                  for p in panels[:2]]
    return Contact([*panels, surface], pairs, points_per_axis=settings.points)


def _constraints(geo: ArrayGeometry, panels: list[Plate], sat_term: RigidBodyTerm,
                 times: tuple[float, float, float]):
    """(hinges, guide wires, drive) of Sec. 7.2: the hinge to the satellite and between
    panels, the wires of B (free) and D (driven along x by d(t) of Eq. 55)."""
    a, w, n = geo.panel_length, geo.width, geo.n_panels

    def edge(x0):
        return lambda x: np.isclose(x[0], x0)

    hinges = [body_hinge(panels[0], 0, edge(0.0), sat_term, name="hinge0")]
    hinges += [Hinge(panels[k], k, edge(a), panels[k + 1], k + 1, edge(0.0), name=f"hinge{k + 1}")
               for k in range(n - 1)]
    mid = 0.5 * w
    kB = n // 2                                  # B = h_{n/2}: far edge of panel n/2
    B0, B1 = geo.stowed_hinge(kB), geo.deployed_hinge(kB)
    D0, D1 = geo.stowed_hinge(n), geo.deployed_hinge(n)
    wires = [GuideWire(panels[kB - 1], kB - 1, (a, mid), B0, B1 - B0, name="wire_B"),
             GuideWire(panels[n - 1], n - 1, (a, mid), D0, D1 - D0, name="wire_D")]
    drv = PrescribedDisplacement(panels[n - 1], n - 1, (a, mid),
                                 lambda t: drive(t, geo.length, geo.s0, *times),
                                 (1.0, 0.0, 0.0), (geo.hinge_x, 0.0, 0.0), name="drive_D")
    return hinges, wires, drv


def deployment(comm: MPI.Comm, material, heat: HeatModel | None = None,
               geometry: ArrayGeometry | None = None, contact: ContactSettings | None = None,
               *, nx: int = 4, ny: int = 2, drive_name: str = "basic",
               drive_times: tuple[float, float, float] | None = None, rho_inf: float = 0.6,
               shadowing: bool = True, shadow_change: float = MAX_CHANGE,
               satellite_mass: float = 2000.0,
               satellite_inertia=(200.0, 200.0, 200.0), prefix: str = "rftc_") -> Deployment:
    """Build the Sec. 7.2 scene: the panels of ``material`` folded as ``geometry``, their
    ``heat`` model (None or model rfc: no temperatures; its ``sun_rise``), the satellite
    (``shadowing``: its shadow on the panels; ``shadow_change``: ``ShadowCaster.max_change``
    of the adaptive step), hinges, guide wires and the drive of Eq. (55) (``drive_times``:
    (t1, t2, t3) instead of those of ``drive_name``), and ``contact`` (None: none)."""
    if drive_name not in DRIVES:
        raise ValueError(f"drive must be one of {tuple(DRIVES)}, got {drive_name!r}")
    if int(ny) != ny or ny < 2 or ny % 2:
        raise ValueError(f"ny must be even (guide-wire points at mid-width), got {ny!r}")
    geo = geometry or ArrayGeometry()
    times = DRIVES[drive_name] if drive_times is None else drive_times
    scene = Model(AlphaParameters(rho_inf))
    # the panels, stowed (Fig. 20b), then the satellite: a 2 m cube whose motion is controlled
    panels = []
    for k in range(geo.n_panels):
        msh = rectangle(comm, geo.panel_length, geo.width, nx, ny)
        msh.name = f"panel{k + 1}_mesh"
        panels.append(Plate(msh, material, name=f"panel{k + 1}", initial=geo.stowed_map(k)))
    alphas = [scene.plate(p).alpha for p in panels]
    sat = RigidBody("satellite", satellite_mass, satellite_inertia)
    for c in range(6):
        sat.prescribe(c, lambda t, v=float(sat.q[c]): v)
    sat_term = RigidBodyTerm(sat)
    scene.body(sat_term)
    # the panels' heat (Sec. 4)
    heat = heat or HeatModel(model="rfc")
    model = heat.model
    thermals = [scene.add(heat.on(p)) for p in panels] if model != "rfc" else []
    thermal_on = bool(thermals) and thermals[0].enabled
    # hinges, guide wires and the drive of Eq. (55)
    hinges, wires, drv = _constraints(geo, panels, sat_term, times)
    for c in (*hinges, *wires, drv):
        scene.add(c)
    # contact between the panels and with the satellite (Sec. 3)
    band = contact.band(geo, material.thickness) if contact is not None else None
    contact_term = scene.add(_contact(geo, panels, sat_term, contact, band)) \
        if contact is not None else None
    # the satellite's shadow on the panels (c_s of Eq. 36)
    shadow = scene.add(ShadowCaster(thermals, boxes=[(sat, -np.ones(3), np.ones(3))],
                                    max_change=shadow_change)) \
        if thermal_on and shadowing else None
    # Newton's strategy as measured over the whole deployment (docs/benchmarks.md, "Newton
    # strategy"): contact or heat take a fresh Jacobian at each step (their active set and
    # shadow change between steps); the mechanics alone full Newton, since in the last phase
    # (the straight array held at its length) a kept Jacobian costs more iterations than it saves
    reuse = "no" if contact_term is None and model == "rfc" else "step"
    sim = scene.finalize(prefix=prefix, newton_options={"jacobian_reuse": reuse},
                         coupling=heat.coupling)
    names, sample = _probes(geo, panels, alphas, thermals if thermal_on else [], hinges,
                            wires, drv, contact_term)
    switches = {"model": model, "contact": "on" if contact is not None else "off",
                "thermal": "on" if thermal_on else "off", "drive": drive_name,
                "drive_times": times, "stowed": geo.stowed, "s0": geo.s0,
                "theta0_deg": np.rad2deg(geo.theta0), "panels": geo.n_panels,
                "panel_length": geo.panel_length, "width": geo.width,
                "nx": nx, "ny": ny, "rho_inf": rho_inf, "shadowing": shadow is not None,
                "shadow_change": shadow_change,
                "coupling": heat.coupling,
                "sun_direction": None if heat.sun is None else heat.sun.direction,
                "heat_variant": heat.variant, "theta": heat.theta,
                "sun_rise_s": heat.sun_rise}
    if contact_term is not None:
        cl = contact_term.pairs[0].law
        switches.update({"strs": "on" if contact.strs else "off", "eps_n": cl.eps_n,
                         "eps_t": cl.eps_t, "mu_s": cl.mu_s, "mu_d": cl.mu_d,
                         "contact_points": contact.points,
                         "strs_points": contact.strs_points, "hinge_band": band})
    return Deployment(geo, panels, thermals, sat, scene.terms(), hinges, wires, drv, sim,
                      sim.system.size, names, sample, shadow, switches, contact_term)


def _probes(geo: ArrayGeometry, panels: list[Plate], alphas: list, thermals: list[ThermalPlate],
            hinges: list, wires: list[GuideWire], drv: PrescribedDisplacement,
            contact: Contact | None):
    """(probe names, sampler) of Sec. 7.2: P = h_1, B = h_2, Q = h_3, D = h_4 (the tip) at
    mid-width (position, displacement from the deployed place, velocity, T1), the drive and
    its error, the constraint residuals, and with contact the panel-panel (STS) and
    panel-satellite (STRS, if it has pairs) totals of the accepted state."""
    n, a, mid = geo.n_panels, geo.panel_length, 0.5 * geo.width
    kB = n // 2
    pts = {"P": 0, "B": 1, "Q": 2, "D": n - 1} if n == 4 else {"P": 0, "B": kB - 1, "D": n - 1}
    probes = {}
    for name, k in pts.items():
        q = {c: panels[k].r[i] for i, c in enumerate("xyz")}
        q["vx"] = alphas[k].v_function[0]
        if thermals:
            q["T1"] = thermals[k].T[1]
        probes[name] = PlateProbes(panels[k].mesh, {name: (a, mid)}, q)
    groups = {}
    if contact is not None:
        sts = [isinstance(contact.bodies[p.master], Plate) for p in contact.pairs]
        groups = {"sts": [p.label for p, s in zip(contact.pairs, sts) if s],
                  "strs": [p.label for p, s in zip(contact.pairs, sts) if not s]}
        groups = {g: labels for g, labels in groups.items() if labels}  # no STRS: no strs.*
    names = [f"{name}.{c}" for name in pts
             for c in ("x", "z", "u", "v", "w", "vx", *(("T1",) if thermals else ()))]
    names += ["drive.d", "drive.error", "hinge.residual", "wire.residual"]
    names += [f"{g}.{c}" for g in groups for c in ("force", "penetration", "active", "slipping")]
    comm = panels[0].mesh.comm

    def sample() -> dict[str, float] | None:
        vals = {name: pr.sample() for name, pr in probes.items()}
        hres = max(h.max_violation() for h in hinges)
        wres = max(max(wi.max_violation() for wi in wires), drv.max_violation())
        totals = {}
        for g, labels in groups.items():
            parts = [contact.summary(lb) for lb in labels]
            totals.update({
                f"{g}.force": float(sum(np.linalg.norm(q["normal_force"]) for q in parts)),
                f"{g}.penetration": max(0.0, -min(q["min_gap"] for q in parts)),
                f"{g}.active": sum(q["active"] for q in parts),
                f"{g}.slipping": sum(q["slipping"] for q in parts)})
        if comm.rank != 0:
            return None
        row = {}
        for name, k in pts.items():
            v = vals[name]
            r = np.array([v[f"{name}.x"], v[f"{name}.y"], v[f"{name}.z"]])
            u = r - geo.deployed_hinge(k + 1)
            row.update({f"{name}.x": r[0], f"{name}.z": r[2], f"{name}.u": u[0],
                        f"{name}.v": u[1], f"{name}.w": u[2], f"{name}.vx": v[f"{name}.vx"]})
            if thermals:
                row[f"{name}.T1"] = v[f"{name}.T1"]
        d = drv.value(drv.t)
        row.update({"drive.d": d, "drive.error": vals["D"]["D.x"] - geo.hinge_x - d,
                    "hinge.residual": hres, "wire.residual": wres, **totals})
        return row

    return names, sample
