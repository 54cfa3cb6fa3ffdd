"""Temperatures of a plate under solar heating: spaces, the heat model and its switches.

``ThermalPlate`` adds the unknown T = [T0, T1] (one blocked 2-vector field, Eq. 40) to a
``Plate``, sets ``plate.T0`` / ``plate.T1`` so the plate's strain energy feels them (Eq. 10),
and builds the theta-method heat residual of Eqs. (66)-(68):

    M_T (p_{n+1} - p_n)/h + theta (K_T p - F_T)_{n+1} + (1 - theta) (K_T p - F_T)_n = 0

with F_T depending on the configuration r through the deformed normal (RFTC), on the
constant incidence alpha_0 only (RFCT), or no temperatures at all (RFC). The residual is a
UFL form, so ``MonolithicSystem([plate.r, thermal.T], [F_r, F_T])`` gets the consistent
coupled Jacobian, including d(heat load)/d(positions) and d(elastic force)/d(T0, T1).
The simulations of a heated plate, monolithic or staggered, are assembled in
``thermal_scene``.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from forms import heat as heat_forms
from forms.heat import ThermalMaterial
from forms.plate import normal

from . import compat
from .elements import cell_frame, dof_weights, hermite_interpolate
from .integrators import ThetaMethod
from .plate import Plate, material_constants

log = logging.getLogger(__name__)

MODELS = ("rftc", "rfct", "rfc")
SPACES = ("Q1", "Q2", "hermite")
DEFAULT_SPACE = "Q2"  # chosen by the convergence study of docs/thermal.md


@dataclass(frozen=True)
class Sun:
    """Solar flux S0 (W/m^2) arriving at incidence ``incidence`` (rad) on the flat reference
    plate's upper face; ``azimuth`` (rad) is the direction of the rays' in-plane component in
    the plate's x-y plane (0: rays travel along +x, i.e. the sun stands over the -x side)."""

    flux: float
    incidence: float = 0.0
    azimuth: float = 0.0

    def __post_init__(self) -> None:
        if not self.flux >= 0.0:
            raise ValueError(f"Sun.flux must be >= 0, got {self.flux!r}")
        if not 0.0 <= self.incidence <= np.pi:
            raise ValueError(f"Sun.incidence must lie in [0, pi], got {self.incidence!r}")

    @property
    def direction(self) -> np.ndarray:
        """Unit vector s of the rays (from the sun to the plate), Eq. (38)."""
        a, p = self.incidence, self.azimuth
        return np.array([np.sin(a) * np.cos(p), np.sin(a) * np.sin(p), -np.cos(a)])


@dataclass(frozen=True)
class HeatModel:
    """The heat model of a scene's plates (Sec. 4): ``model`` rftc | rfct | rfc (no
    temperatures), the ``material`` and the ``sun``, the space of [T0, T1], the T1 equation
    (``variant``, Eq. 47), the theta-method's ``theta`` (Eq. 68), the ambient temperature
    T_a of the emission, the ``sun_rise`` time (s; 0: the sun switched on at t = 0) and the
    ``coupling`` of the temperatures with the mechanics: monolithic (one Newton solve, Eq.
    69) or staggered (the temperatures first, with the last step's configuration)."""

    model: str = "rftc"
    material: ThermalMaterial | None = None
    sun: Sun | None = None
    space: str = DEFAULT_SPACE
    variant: str = "galerkin"
    theta: float = 0.5
    ambient_temperature: float = 0.0
    sun_rise: float = 0.0
    coupling: str = "monolithic"

    def on(self, plate: Plate, **loads) -> ThermalPlate:
        """The ThermalPlate of ``plate`` (``loads``: ThermalPlate's prescribed fluxes and
        source)."""
        return ThermalPlate(plate, self.material, model=self.model, sun=self.sun,
                            space=self.space, variant=self.variant, theta=self.theta,
                            ambient_temperature=self.ambient_temperature,
                            sun_rise=self.sun_rise, **loads)


def temperature_space(msh, space: str = DEFAULT_SPACE) -> fem.FunctionSpace:
    """Blocked 2-vector space for T = [T0, T1]: Lagrange Q1, Q2 or the BFS Hermite element."""
    if space == "Q1":
        return compat.function_space(msh, compat.lagrange_element(msh, 1, (2,)))
    if space == "Q2":
        return compat.function_space(msh, compat.lagrange_element(msh, 2, (2,)))
    if space == "hermite":
        cell_frame(msh)
        return compat.function_space(msh, compat.bfs_element((2,)))
    raise ValueError(f"temperature space must be one of {SPACES}, got {space!r}")


class HeatIntegrator(ThetaMethod):
    """Theta-method state of T that also keeps the configuration r_n of the last step, for
    the heat load at t_n (Eq. 68), and the values at t_n of time-dependent load constants:
    ``loads`` pairs (value at t_{n+1}, value at t_n) are rolled when a step is accepted."""

    def __init__(self, T: fem.Function, theta: float, r: fem.Function) -> None:
        super().__init__(T, theta)
        self.r = r
        self.r_n = fem.Function(r.function_space)
        self.r_n.x.array[:] = r.x.array
        self.loads: list[tuple[fem.Constant, fem.Constant]] = []

    def hold_loads(self) -> None:
        """The loads' current values as their values at t_n too (after a step is accepted,
        and for a load set for t0)."""
        for new, old in self.loads:
            old.value = new.value

    def set_initial(self) -> None:
        """Current T, r and loads as the state at t0."""
        self.p_n.x.array[:] = self.p.x.array
        self.r_n.x.array[:] = self.r.x.array
        self.hold_loads()

    def update(self) -> None:
        super().update()
        self.r_n.x.array[:] = self.r.x.array
        self.hold_loads()

    def state(self) -> dict[str, np.ndarray]:
        """p_n, r_n and the load values at t_n (checkpoint)."""
        loads = {f"load{k}_n": np.asarray(old.value) for k, (_, old) in enumerate(self.loads)}
        return {**super().state(), "r_n": self.r_n.x.array, **loads}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`state`."""
        super().set_state(state)
        self.r_n.x.array[:] = state["r_n"]
        for k, (_, old) in enumerate(self.loads):
            old.value = state[f"load{k}_n"]


class ThermalPlate:
    """Heat model of one plate (Sec. 4) with the RFTC / RFCT / RFC switch.

    ``variant``: "galerkin" (default, b1 = h^3/12) or "literal" (b1 = 0 of Eq. 47; the T1
    equation is then algebraic and enforced at t_{n+1}). ``prescribed_top/bottom``: absorbed
    fluxes independent of the geometry (W/m^2); ``source``: Q_T (W/m^3);
    ``ambient_temperature``: T_a of the emission (K). ``shadow`` (c_s) is a Q1 field, 1.

    ``sun_rise`` > 0: the solar flux rises linearly from 0 to S0 over that time (s) instead
    of switching on at t = 0 (``set_time``, the TimeDependent role of a Model part). A sun
    that rises slowly against the structure's periods loads it quasi-statically: the
    vibration a sudden start excites (a step of the thermal moment) is then absent.

    Other time-dependent loads (an eclipse, a varying flux): set ``solar_flux``,
    ``prescribed_top``, ``prescribed_bottom`` or ``source`` (``fem.Constant``, the values at
    t_{n+1}) in the simulation's ``before_step`` hooks (``f(t_new)``); the load at t_n of the
    theta-method keeps the value of the last accepted step (``HeatIntegrator.loads``).
    """

    def __init__(self, plate: Plate, material: ThermalMaterial, model: str = "rftc",
                 sun: Sun | None = None, space: str = DEFAULT_SPACE,
                 variant: str = "galerkin", theta: float = 0.5, prescribed_top: float = 0.0,
                 prescribed_bottom: float = 0.0, source: float = 0.0,
                 ambient_temperature: float = 0.0, sun_rise: float = 0.0) -> None:
        if model not in MODELS:
            raise ValueError(f"thermal model must be one of {MODELS}, got {model!r}")
        if variant not in heat_forms.VARIANTS:
            raise ValueError(f"heat variant must be one of {heat_forms.VARIANTS}, got {variant!r}")
        if not ambient_temperature >= 0.0:
            raise ValueError(f"ambient_temperature must be >= 0 K, got {ambient_temperature!r}")
        if not sun_rise >= 0.0:
            raise ValueError(f"sun rise duration must be >= 0 s, got {sun_rise!r}")
        self.plate = plate
        self.material = material
        self.model = model
        self.variant = variant
        self.sun = sun or Sun(0.0)
        self.sun_rise = float(sun_rise)
        self.space_name = space
        msh = plate.mesh
        self.T = None
        self.integrator = None
        if model == "rfc":
            return
        self.V = temperature_space(msh, space)
        self.T = fem.Function(self.V, name=f"{plate.name}_T")
        self.integrator = HeatIntegrator(self.T, theta, plate.r)
        self._set_error_weights()
        plate.T0, plate.T1 = self.T[0], self.T[1]
        # a rising sun's flux at t0 is the risen fraction at t0: none
        self.solar_flux = fem.Constant(msh, float(self.sun.flux) * self._risen(0.0))
        self.sun_direction = fem.Constant(msh, self.sun.direction)
        self.prescribed_top = fem.Constant(msh, float(prescribed_top))
        self.prescribed_bottom = fem.Constant(msh, float(prescribed_bottom))
        self.source = fem.Constant(msh, float(source))
        loads = (self.solar_flux, self.prescribed_top, self.prescribed_bottom, self.source)
        self._loads_n = tuple(fem.Constant(msh, float(c.value)) for c in loads)
        self.integrator.loads = list(zip(loads, self._loads_n))
        self.ambient_temperature = float(ambient_temperature)
        # material and load values as fem.Constants: a parameter sweep compiles once
        self.c = material_constants(msh, material)
        self._ambient = fem.Constant(msh, self.ambient_temperature)
        c0 = float(np.cos(self.sun.incidence))
        self._constant_view = (fem.Constant(msh, max(c0, 0.0)), fem.Constant(msh, max(-c0, 0.0)))
        self.shadow = fem.Function(compat.function_space(msh, compat.lagrange_element(msh, 1)),
                                   name=f"{plate.name}_c_s")
        self.shadow.x.array[:] = 1.0

    @property
    def enabled(self) -> bool:
        """False for the RFC model (no temperature unknowns)."""
        return self.T is not None

    def _risen(self, t: float) -> float:
        """The fraction min(1, t / sun_rise) of S0 the sun gives at t (1 without a rise)."""
        return min(1.0, max(0.0, t) / self.sun_rise) if self.sun_rise > 0.0 else 1.0

    def set_time(self, t: float) -> None:
        """S0(t) = S0 min(1, t / sun_rise) for the step ending at t (with a sun rise)."""
        if self.enabled and self.sun_rise > 0.0:
            self.solar_flux.value = float(self.sun.flux) * self._risen(t)

    # -- the heat equations ---------------------------------------------------------------
    def view_factors(self, r):
        """(xi^+, xi^-): from the deformed normal of r (RFTC) or from alpha_0 (RFCT)."""
        if self.model == "rftc":
            c_top, c_bot = heat_forms.cos_incidence(normal(r), self.sun_direction)
            return heat_forms.view_factor(c_top), heat_forms.view_factor(c_bot)
        return self._constant_view

    def fluxes(self, r, T, previous: bool = False):
        """(q^+, q^-) of Eq. (36) for configuration r and temperatures T; ``previous``: with
        the loads of the last accepted step (t_n)."""
        xi_top, xi_bot = self.view_factors(r)
        solar, top, bottom, _ = self._loads(previous)
        mat = self.material
        return heat_forms.surface_fluxes(T[0], T[1], self.plate.c.thickness, self.c, xi_top,
                                         xi_bot, solar, self.shadow, top, bottom, self._ambient,
                                         emission=mat.emissivity_top > 0.0
                                         or mat.emissivity_bottom > 0.0)

    def _loads(self, previous: bool):
        """(solar flux, prescribed top, prescribed bottom, source) at t_{n+1} or t_n."""
        if previous:
            return self._loads_n
        return self.solar_flux, self.prescribed_top, self.prescribed_bottom, self.source

    def _load_terms(self, r, T, dT, previous: bool = False):
        q_top, q_bot = self.fluxes(r, T, previous)
        return heat_forms.conduction_and_load(T[0], T[1], dT[0], dT[1], self.c.conductivity,
                                              self.plate.c.thickness, q_top, q_bot,
                                              self._loads(previous)[3], self.variant)

    def residual(self, r=None) -> ufl.Form:
        """Theta-method heat residual (Eqs. 66-68) in the unknown T; the load at t_{n+1} uses
        configuration ``r`` (default: the plate's unknown; the staggered scheme passes r_n)."""
        self._require()
        r = self.plate.r if r is None else r
        it = self.integrator
        th = it.theta
        dT = ufl.TestFunction(self.V)
        m = self.plate.c
        rate = it.rate
        C = heat_forms.capacity(rate[0], rate[1], dT[0], dT[1], m.rho,
                                self.c.specific_heat, m.thickness, self.variant)
        R0, R1 = self._load_terms(r, self.T, dT)
        R0n, R1n = self._load_terms(it.r_n, it.p_n, dT, previous=True)
        F = C + th * R0 + (1.0 - th) * R0n
        if self.variant == "literal":
            F = F + R1  # algebraic: enforced at t_{n+1}
        else:
            F = F + th * R1 + (1.0 - th) * R1n
        return F * self.plate.dx

    def steady_residual(self, r=None) -> ufl.Form:
        """K_T p - F_T = 0 (no rates): the steady heat equations."""
        self._require()
        r = self.plate.r if r is None else r
        R0, R1 = self._load_terms(r, self.T, ufl.TestFunction(self.V))
        return (R0 + R1) * self.plate.dx

    def set_temperature(self, builder) -> None:
        """T <- the interpolant of X -> builder(X) (a UFL 2-vector [T0, T1] of the material
        coordinates); the Hermite space gets its nodal derivatives exactly."""
        self._require()
        if self.space_name == "hermite":
            hermite_interpolate(self.T, cell_frame(self.plate.mesh), builder)
        else:
            pts = compat.interpolation_points(self.V)
            X = ufl.SpatialCoordinate(self.plate.mesh)
            self.T.interpolate(compat.expression(builder(X), pts))
        self.integrator.set_initial()

    def residual_fields(self) -> list[tuple[fem.Function, ufl.Form]]:
        """(T, heat residual) for the monolithic system (Model role); none for RFC."""
        return [(self.T, self.residual())] if self.enabled else []

    def lagged_fields(self) -> list[tuple[fem.Function, ufl.Form]]:
        """(T, heat residual with the configuration of the last step) for a staggered step
        (Model role); none for RFC."""
        return [(self.T, self.residual(self.integrator.r_n))] if self.enabled else []

    def _set_error_weights(self) -> None:
        """Units of the local error estimate of T = [T0, T1] (rftc_fem/integrators.py): in
        kelvin, T1 (K/m) times half the thickness (the face-to-mid-plane difference); in
        metres, the displacement over the plate's span L that the error makes through the
        thermal strain: alpha L per K of T0 (stretching), alpha L^2 / 2 per K/m of T1 (the
        thermal curvature alpha T1 over a cantilever of length L)."""
        m, x = self.plate.material, self.plate.mesh.geometry.x[:, :2]
        comm = self.plate.mesh.comm
        lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
        if len(x):
            lo, hi = x.min(axis=0), x.max(axis=0)
        lo, hi = (np.array([comm.allreduce(float(v), op=op) for v in a])
                  for a, op in ((lo, MPI.MIN), (hi, MPI.MAX)))
        span = float(np.hypot(*(hi - lo)))
        alpha = max(abs(m.alpha_x), abs(m.alpha_y))
        it = self.integrator
        base, blocks = dof_weights(self.V), len(it.weights) // 2  # entries T0, T1, T0, ...
        it.weights = base * np.tile([1.0, 0.5 * m.thickness], blocks)
        it.position_weights = base * np.tile([alpha * span, 0.5 * alpha * span**2], blocks)

    def time_integrators(self) -> list[HeatIntegrator]:
        """The theta-method state of T (Model role); none for RFC."""
        return [self.integrator] if self.enabled else []

    def quantities(self) -> dict:
        """UFL expressions for probes and XDMF output."""
        return {} if not self.enabled else {"T0": self.T[0], "T1": self.T[1]}

    def _require(self) -> None:
        if not self.enabled:
            raise RuntimeError("thermal model 'rfc' has no temperature unknowns")

    @property
    def num_dofs(self) -> int:
        if not self.enabled:
            return 0
        return self.V.dofmap.index_map.size_global * self.V.dofmap.index_map_bs
