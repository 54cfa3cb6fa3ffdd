"""Satellite building blocks: a cube hub with a solar array clamped to one face (Sec. 7.1)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import ufl
from mpi4py import MPI

from forms.plate import PlateMaterial

from .integrators import AlphaParameters, GeneralizedAlpha
from .joints import Clamp, RigidBodyTerm
from .model import Model
from .plate import Plate, rectangle
from .probes import PlateProbes
from .rigid import RigidBody
from .shadow import MAX_CHANGE, ShadowCaster
from .simulation import Simulation
from .thermal import HeatModel, ThermalPlate


@dataclass
class HubArray:
    """A hub (RigidBody) and an array (Plate) clamped along its root edge x = 0."""

    hub: RigidBody
    plate: Plate
    hub_term: RigidBodyTerm
    clamp: Clamp

    @property
    def terms(self) -> list:
        return [self.hub_term, self.clamp]


def hub_and_array(comm: MPI.Comm, material: PlateMaterial, length: float = 8.0,
                  width: float = 1.0, nx: int = 16, ny: int = 2, hub_size: float = 2.0,
                  hub_mass: float = 2000.0, hub_inertia=(200.0, 200.0, 200.0),
                  linear: bool = False, quadrature_degree: int = 6,
                  membrane: str = "full") -> HubArray:
    """Table 1 satellite: cube hub centred at the origin, array along +x from the face x =
    hub_size/2, centred in y, in the plane z = 0; its material x runs from root to tip."""
    if not hub_size > 0:
        raise ValueError(f"hub_size must be positive, got {hub_size!r}")
    x0 = 0.5 * hub_size

    def initial(X):
        return ufl.as_vector([x0 + X[0], X[1] - 0.5 * width, 0.0])

    plate = Plate(rectangle(comm, length, width, nx, ny), material, name="array",
                  initial=initial, linear=linear, quadrature_degree=quadrature_degree,
                  membrane=membrane)
    hub = RigidBody("hub", hub_mass, hub_inertia)
    term = RigidBodyTerm(hub)
    clamp = Clamp(plate, 0, plate.vertices_where(lambda x: np.isclose(x[0], 0.0)), term)
    return HubArray(hub, plate, term, clamp)


def deflection_in_body_frame(body: RigidBody, r_point: np.ndarray,
                             X_body: np.ndarray) -> np.ndarray:
    """Eq. (53): u = A^T (r - r_c) - X', the point's displacement seen from the hub frame
    (X' its undeformed position in that frame)."""
    A = body.rotation()
    return A.T @ (np.asarray(r_point) - body.q[:3]) - np.asarray(X_body)


def maneuver_rate(t: float, t_b: float = 200.0, t_s: float | None = None,
                  omega_s: float = np.pi / 50.0) -> float:
    """Prescribed omega_y(t) of Eq. (54)."""
    t_s = t_b / 8.0 if t_s is None else t_s
    if t < 0.0 or t >= t_b:
        return 0.0
    if t < t_s:
        return omega_s / t_s * (t - t_s / (2 * np.pi) * np.sin(2 * np.pi * t / t_s))
    if t < t_b - t_s:
        return omega_s
    tau = t_b - t
    return omega_s / t_s * (tau - t_s / (2 * np.pi) * np.sin(2 * np.pi * tau / t_s))


def maneuver_angle(t: float, t_b: float = 200.0, t_s: float | None = None,
                   omega_s: float = np.pi / 50.0) -> float:
    """The rotation angle int_0^t omega_y dt of Eq. (54), in closed form."""
    t_s = t_b / 8.0 if t_s is None else t_s
    k = (t_s / (2 * np.pi)) ** 2

    def ramp(tt: float) -> float:  # int_0^tt of the first branch
        return omega_s / t_s * (0.5 * tt * tt + k * (np.cos(2 * np.pi * tt / t_s) - 1.0))

    total = omega_s * (t_b - t_s)
    if t <= 0.0:
        return 0.0
    if t < t_s:
        return ramp(t)
    if t < t_b - t_s:
        return ramp(t_s) + omega_s * (t - t_s)
    if t < t_b:
        return total - ramp(t_b - t)
    return total


@dataclass
class Satellite:
    """The assembled satellite scene: hub + array (+ heat model), its simulation, probes."""

    parts: HubArray
    thermal: ThermalPlate
    simulation: Simulation
    alpha: GeneralizedAlpha
    dofs: int
    probe_names: list[str]
    sample: Callable[[], dict[str, float] | None]
    shadow: ShadowCaster | None = None


def satellite(comm: MPI.Comm, material: PlateMaterial, heat: HeatModel, length: float = 8.0,
              width: float = 1.0, nx: int = 16, ny: int = 2, *, rho_inf: float = 0.6,
              prescribed_motion=None, release_at: float | None = None,
              hub_mass: float = 2000.0, hub_inertia=(200.0, 200.0, 200.0),
              shadowing: bool = False, shadow_change: float = MAX_CHANGE,
              membrane: str = "full", prefix: str = "rftc_") -> Satellite:
    """Table 1 satellite with the array's ``heat`` model (rftc | rfct | rfc).

    ``prescribed_motion(t) -> (position, angles)`` holds the hub on a given trajectory
    (Sec. 7.1.3); otherwise the hub floats freely. ``release_at``: after that time the hub's
    Cardan angle about y_c is free (the applied angular velocity released, Sec. 7.1.3),
    its other coordinates still held. ``shadowing``: the hub (a 2 m cube) casts
    its shadow on the array (c_s of Eq. 36, rftc_fem/shadow.py), updated after each accepted
    step; with the sun's in-plane component toward the hub it covers the root region
    (``shadow_change``: ``ShadowCaster.max_change`` of the adaptive step). The
    sun rises as ``heat.sun_rise`` says (``thermal.ThermalPlate``). Probes: P at the array's
    free corner (P.w in the hub frame, Eq. 53; P.T0, P.T1), hub.vz, hub.wy (body-frame angular
    velocity about y_c), plus the clamp's constraint residual. ``membrane``: the array's
    membrane rule (``Plate``).
    """
    parts = hub_and_array(comm, material, length, width, nx, ny, hub_mass=hub_mass,
                          hub_inertia=hub_inertia, membrane=membrane)
    plate, hub = parts.plate, parts.hub
    if prescribed_motion is not None:
        for k in range(6):
            hub.prescribe(k, lambda t, k=k: float(np.concatenate(prescribed_motion(t))[k]),
                          until=release_at if k == 4 else None)
    scene = Model(AlphaParameters(rho_inf))
    array = scene.plate(plate)
    scene.body(parts.hub_term)
    thermal = scene.add(heat.on(plate))
    scene.add(parts.clamp)
    shadow = None
    if shadowing and thermal.enabled:
        half = np.ones(3)                      # the 2 m cube of hub_and_array
        shadow = scene.add(ShadowCaster([thermal], boxes=[(hub, -half, half)],
                                        max_change=shadow_change))
    # modified Newton as measured to keep the probes (docs/benchmarks.md, "Newton strategy"):
    # the free satellite (with or without the hub's shadow) keeps a Jacobian across steps;
    # the prescribed motion (the maneuver) takes a fresh one at each step
    reuse = "yes" if prescribed_motion is None else "step"
    sim = scene.finalize(prefix=prefix, newton_options={"jacobian_reuse": reuse},
                         coupling=heat.coupling)
    names, sample = _satellite_probes(plate, hub, thermal, parts.clamp, length, width)
    return Satellite(parts, thermal, sim, array.alpha, sim.system.size, names, sample, shadow)


def _satellite_probes(plate: Plate, hub: RigidBody, thermal: ThermalPlate, clamp: Clamp,
                      length: float, width: float):
    """(probe names, sampler) of the satellite scene (see ``satellite``)."""
    X_P = np.array([1.0 + length, 0.5 * width, 0.0])  # undeformed P in the hub frame
    q = {"x": plate.r[0], "y": plate.r[1], "z": plate.r[2], **thermal.quantities()}
    probes = PlateProbes(plate.mesh, {"P": (length, width)}, q)
    temps = [n for n in probes.names if n.split(".")[1] in ("T0", "T1")]
    names = ["P.w", "P.u", "P.v", *temps, "hub.vz", "hub.wy", "hub.theta_y", "clamp.residual"]

    def sample() -> dict[str, float] | None:
        d = probes.sample()
        res = clamp.max_violation()
        if d is None:
            return None
        u = deflection_in_body_frame(hub, [d["P.x"], d["P.y"], d["P.z"]], X_P)
        return {"P.w": u[2], "P.u": u[0], "P.v": u[1], **{n: d[n] for n in temps},
                "hub.vz": hub.velocity()[2], "hub.wy": hub.angular_velocity()[1],
                "hub.theta_y": hub.q[4], "clamp.residual": res}

    return names, sample
