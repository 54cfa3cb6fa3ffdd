"""Deployment of a folded solar array from a controlled satellite (paper Sec. 7.2, Fig. 20).

One side of the array (the paper analyses one side by symmetry): ``n_panels`` = 4 equal
panels of a = L^P / 4 = 1.25 m x W^P = 1 m, each its own Plate mesh (material x along the
panel, y across), chained by hinges along their y edges; panel 1 is hinged to the
satellite (a 2 m cube, fixed: its motion is controlled) on the face x = 1 m.

Stowed configuration (Fig. 20b): a zig-zag in the x-z plane with the angle theta_0
between adjacent panels: panel k (k = 0, 1, ...) runs from hinge point h_k in the direction
d_k = (+-cos(theta_0/2), 0, sin(theta_0/2)) (+ for even k), so every panel is a rigid
rotation of its flat mesh and the map is linear (exact in the bicubic space). The hinge
points h_0 = A (satellite), h_1 ... h_4 = D (the tip) alternate between the satellite's
hinge line and one panel length out. Deployed: all panels flat, h_k = A + k a e_x.

Guide wires (the paper's points B and D): B = h_2 (panels 2|3) and D = h_4 (the tip), at
mid-width, each on the straight line from its stowed to its deployed position. D is driven
along x by d(t) of Eq. (55) (x_D = x_A + d(t), so d(t_3) = L^P is the deployed tip), B
moves freely along its wire: the panel pairs (1, 2) and (3, 4) unfold in turn, as in the
paper. With four equal panels hinged at the satellite the tip starts on the hinge line, so
s_0 = x_D(0) - x_A = 0 here, not the paper's 0.25 L^P cos(theta_0/2) (that is the stowed
x-distance of h_1 / h_3; see docs/deployment.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import ufl
from mpi4py import MPI

from meshes import FoldedArray

from .hinges import GuideWire, Hinge, PrescribedDisplacement, body_hinge
from .joints import RigidBodyTerm
from .plate import Plate, rectangle
from .rigid import RigidBody

DRIVES = {"basic": (12.0, 108.0, 120.0), "fast": (6.0, 54.0, 60.0), "slow": (18.0, 162.0, 180.0)}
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
    panels: list
    thermals: list
    satellite: RigidBody
    terms: list
    hinges: list
    wires: list
    drive: PrescribedDisplacement
    simulation: object
    dofs: int
    probe_names: list
    sample: object
    shadow: object = None
    switches: dict = field(default_factory=dict)
    contact: object = None

    def max_hinge_violation(self) -> float:
        return max(h.max_violation() for h in self.hinges)


def _contact(geo: "ArrayGeometry", panels, sat_term, law, band: float,
             points_per_axis: int = 3):
    """The Sec. 7.2 contact term: panel k+1 (slave) on panel k, panels 1-2 on the satellite."""
    from forms.contact import ContactLaw
    from .contact import Contact, ContactPair, RigidSurface
    law = law or ContactLaw(eps_n=1e5, eps_t=1e5, mu_s=0.3, mu_d=0.3)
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
    pairs += [ContactPair(p.name, surface.name, law) for p in panels[:2]]
    return Contact([*panels, surface], pairs, points_per_axis=points_per_axis)


def deployment(comm: MPI.Comm, material, thermal_material=None, model: str = "rftc", sun=None,
               geometry: ArrayGeometry | None = None, nx: int = 4, ny: int = 2,
               drive_name: str = "basic", rho_inf: float = 0.6, contact: bool = False,
               shadowing: bool = True, temperature_space: str | None = None,
               satellite_mass: float = 2000.0, satellite_inertia=(200.0, 200.0, 200.0),
               law=None, drive_times: tuple[float, float, float] | None = None,
               hinge_band: float | None = None, contact_points: int = 3,
               variant: str = "galerkin", theta: float = 0.5,
               prefix: str = "rftc_") -> Deployment:
    """Build the Sec. 7.2 scene. ``model``: rftc | rfct | rfc (rfc: no temperatures).

    ``contact``: STS between adjacent panels and STRS of panels 1-2 against the satellite
    (a 2 m box), with ``law`` (default: eps_N = eps_T = 1e5 N/m^3, mu_s = mu_d = 0.3),
    ``contact_points``^2 slave points per cell, and the band of width ``hinge_band`` (m,
    default 1.5 h / sin(theta_0)) along each hinge left out. ``drive_times``: (t1, t2, t3)
    of Eq. (55) instead of those of ``drive_name``. ``variant``, ``theta``: the heat model's
    T1 equation and theta-method (rftc_fem/thermal.py).
    """
    from .assembly import MonolithicSystem
    from .integrators import AlphaParameters, GeneralizedAlpha
    from .probes import PlateProbes
    from .simulation import Simulation
    from .thermal import DEFAULT_SPACE, ThermalPlate

    if drive_name not in DRIVES:
        raise ValueError(f"drive must be one of {tuple(DRIVES)}, got {drive_name!r}")
    if int(ny) != ny or ny < 2 or ny % 2:
        raise ValueError(f"ny must be even (guide-wire points at mid-width), got {ny!r}")
    geo = geometry or ArrayGeometry()
    a, w, n = geo.panel_length, geo.width, geo.n_panels
    panels = []
    for k in range(n):
        msh = rectangle(comm, a, w, nx, ny)
        msh.name = f"panel{k + 1}_mesh"
        panels.append(Plate(msh, material, name=f"panel{k + 1}", initial=geo.stowed_map(k)))
    sat = RigidBody("satellite", satellite_mass, satellite_inertia)
    for c in range(6):
        sat.prescribe(c, lambda t, v=float(sat.q[c]): v)
    sat_term = RigidBodyTerm(sat)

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
    t1, t2, t3 = DRIVES[drive_name] if drive_times is None else drive_times
    s0 = geo.s0

    def d_of_t(t):
        return drive(t, geo.length, s0, t1, t2, t3)

    drv = PrescribedDisplacement(panels[n - 1], n - 1, (a, mid), d_of_t, (1.0, 0.0, 0.0),
                                 (geo.hinge_x, 0.0, 0.0), name="drive_D")

    thermals = [ThermalPlate(p, thermal_material, model=model, sun=sun,
                             space=temperature_space or DEFAULT_SPACE, variant=variant,
                             theta=theta) for p in panels] \
        if model != "rfc" else []
    thermal_on = bool(thermals) and thermals[0].enabled
    params = AlphaParameters(rho_inf)
    alphas = [GeneralizedAlpha(p.r, params) for p in panels]
    sat_alpha = sat.integrate(params)
    unknowns = [p.r for p in panels] + ([th.T for th in thermals] if thermal_on else [])
    residuals = [p.dynamic_residual(al.acceleration, al.velocity) for p, al in zip(panels, alphas)]
    if thermal_on:
        residuals += [th.residual() for th in thermals]
    terms = [sat_term, *hinges, *wires, drv]
    band = 1.5 * material.thickness / np.sin(geo.theta0) if hinge_band is None else hinge_band
    contact_term = _contact(geo, panels, sat_term, law, band, contact_points) \
        if contact else None
    if contact_term is not None:
        terms.append(contact_term)
    system = MonolithicSystem(unknowns, residuals, [], global_terms=terms)
    integrators = alphas + [sat_alpha] + ([th.integrator for th in thermals] if thermal_on else [])
    if contact_term is not None:
        integrators.append(contact_term)  # commits / reverts the friction history

    shadow = None
    if thermal_on and shadowing:
        from .shadow import ShadowCaster
        half = 1.0  # satellite half size (2 m cube)
        shadow = ShadowCaster(thermals, boxes=[(sat, -half * np.ones(3), half * np.ones(3))])

    def before(t):
        sat.set_time(t)
        drv.set_time(t)

    def after(t):
        if shadow is not None:
            shadow.update()  # c_s of the next step from this accepted step (one-step lag)

    # modified Newton where it was measured to keep the probes (docs/benchmarks.md): the
    # mechanics alone; contact and the shadow's switching keep full Newton
    reuse = contact_term is None and model == "rfc"
    sim = Simulation(system, integrators, before_step=before, after_step=after, prefix=prefix,
                     newton_options={"jacobian_reuse": int(reuse)})
    if shadow is not None:  # c_s is kept by the after-step hook: checkpointed with the state
        from .checkpoint import FunctionState
        sim.state_holders.append(FunctionState(*(th.shadow for th in thermals)))
    after(0.0)
    sat.set_time(0.0)
    before(0.0)

    # -- probes: P = h_1, B = h_2, Q = h_3, D = h_4 (tip), at mid-width ---------------------
    pts = {"P": 0, "B": 1, "Q": 2, "D": n - 1} if n == 4 else {"P": 0, "B": kB - 1, "D": n - 1}
    probes = {}
    for name, k in pts.items():
        q = {c: panels[k].r[i] for i, c in enumerate("xyz")}
        q["vx"] = alphas[k].v_function[0]
        if thermal_on:
            q["T1"] = thermals[k].T[1]
        probes[name] = PlateProbes(panels[k].mesh, {name: (a, mid)}, q)
    names = []
    for name, k in pts.items():
        names += [f"{name}.{c}" for c in ("x", "z", "u", "v", "w", "vx")]
        if thermal_on:
            names.append(f"{name}.T1")
    names += ["drive.d", "drive.error", "hinge.residual", "wire.residual"]
    if contact_term is not None:
        # panel-panel (STS) and panel-satellite (STRS) totals of the accepted state
        sts = [isinstance(contact_term.bodies[p.master], Plate) for p in contact_term.pairs]
        groups = {"sts": [p.label for p, s in zip(contact_term.pairs, sts) if s],
                  "strs": [p.label for p, s in zip(contact_term.pairs, sts) if not s]}
        names += [f"{g}.{c}" for g in groups
                  for c in ("force", "penetration", "active", "slipping")]
    state = {"t": 0.0}
    original_before = before

    def before_and_time(t):
        state["t"] = t
        original_before(t)

    sim.before_step = before_and_time

    def sample():
        vals = {name: pr.values() for name, pr in probes.items()}
        hres = max(h.max_violation() for h in hinges)
        wres = max(max(wi.max_violation() for wi in wires), drv.max_violation())
        contact_row = []
        if contact_term is not None:
            for labels in groups.values():
                parts = [contact_term.summary(lb) for lb in labels]
                contact_row += [float(sum(np.linalg.norm(q["normal_force"]) for q in parts)),
                                max(0.0, -min(q["min_gap"] for q in parts)),
                                sum(q["active"] for q in parts),
                                sum(q["slipping"] for q in parts)]
        if comm.rank != 0:
            return None
        row = []
        for name, k in pts.items():
            v = dict(zip(probes[name].names, vals[name]))
            r = np.array([v[f"{name}.x"], v[f"{name}.y"], v[f"{name}.z"]])
            u = r - geo.deployed_hinge(k + 1)
            row += [r[0], r[2], u[0], u[1], u[2], v[f"{name}.vx"]]
            if thermal_on:
                row.append(v[f"{name}.T1"])
        d = d_of_t(state["t"])
        xD = dict(zip(probes["D"].names, vals["D"]))["D.x"]
        row += [d, xD - geo.hinge_x - d, hres, wres, *contact_row]
        return row

    dofs = system.size
    switches = {"model": model, "contact": "on" if contact else "off",
                "thermal": "on" if thermal_on else "off", "drive": drive_name,
                "drive_times": (t1, t2, t3), "s0": s0, "theta0_deg": np.rad2deg(geo.theta0),
                "panels": n, "panel_length": a, "width": w, "nx": nx, "ny": ny,
                "rho_inf": rho_inf, "shadowing": shadow is not None,
                "sun_direction": None if sun is None else sun.direction,
                "heat_variant": variant, "theta": theta}
    if contact_term is not None:
        cl = contact_term.pairs[0].law
        switches.update({"eps_n": cl.eps_n, "eps_t": cl.eps_t, "mu_s": cl.mu_s, "mu_d": cl.mu_d,
                         "contact_points": contact_points, "hinge_band": band})
    return Deployment(geo, panels, thermals, sat, terms, hinges, wires, drv, sim, dofs, names,
                      sample, shadow, switches, contact_term)
