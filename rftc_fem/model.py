"""A scene as one model: every part added once, its roles found from what it implements.

A part of a scene -- a plate, a heat field, a rigid body, a hinge, a guide wire, the contact,
the shadow caster -- is added to a :class:`Model` once (``model.add(part)``). The model asks
each part which roles it has through the protocols below and :meth:`Model.finalize` builds
the ``Simulation`` from them:

========================  ==================================================================
role (protocol)           what the model does with it
========================  ==================================================================
:class:`Fields`           ``residual_fields()``: unknown fields and their residual forms,
                          rows of the monolithic system (Eq. 69)
:class:`Term`             is a GlobalTerm (rftc_fem/assembly.py: rigid-body coordinates,
                          multipliers, contact); :class:`Terms`: ``global_terms()`` of a
                          part made of several
:class:`Integrator`       is time-stepped state: ``prepare(h)`` / ``update()`` /
                          ``restore()`` of every step; :class:`Integrated`:
                          ``time_integrators()`` of a part that has some
:class:`TimeDependent`    ``set_time(t_new)`` before each step (prescribed motions, drives,
                          a rising sun)
:class:`AfterStep`        ``after_step(t)`` after each accepted step (the shadow, Eq. 36)
:class:`StepLimiter`      ``max_step()``: the largest step the trial state admits (contact)
:class:`StepForecast`     ``next_step()``: the largest next step of an adaptive run, from the
                          accepted state (the shadow's rate of change)
:class:`Lagged`           ``lagged_fields()``: the fields a staggered step solves first, with
                          the others of the last step (``finalize(coupling="staggered")``)
``checkpoint.Stateful``   a state holder checkpointed with the run (when the part is neither
                          a term nor an integrator, which are checkpointed as such)
========================  ==================================================================

A part with several roles (``Contact`` is a term, an integrator, a step limiter) is still
added once; the same part added twice, or two parts contributing the same term, integrator
or unknown, is refused. The order of addition is the order of the unknowns, terms,
integrators and hooks (the layout of the monolithic system).

:class:`PlateDynamics` and :class:`BodyDynamics` give a ``Plate`` and a ``RigidBody`` their
generalized-alpha states (Eqs. 56-58); ``ThermalPlate`` is a part as it is.
"""
from __future__ import annotations

from typing import Protocol, Sequence, runtime_checkable

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from .assembly import GlobalTerm, MonolithicSystem
from .checkpoint import Stateful
from .integrators import AlphaParameters, GeneralizedAlpha
from .joints import RigidBodyTerm
from .newton import NewtonSolver
from .plate import Plate
from .simulation import Hook, Simulation


@runtime_checkable
class Fields(Protocol):
    """Contributes unknown fields, each with its residual form (Eq. 69)."""

    def residual_fields(self) -> Sequence[tuple[fem.Function, ufl.Form]]: ...


@runtime_checkable
class Lagged(Protocol):
    """Contributes fields that a staggered step solves first, with the other fields at
    their state of the last step (Sec. 5's 'traditional uncoupled method')."""

    def lagged_fields(self) -> Sequence[tuple[fem.Function, ufl.Form]]: ...


@runtime_checkable
class Term(GlobalTerm, Protocol):
    """Is a global term of the monolithic system (rftc_fem/assembly.py ``GlobalTerm``)."""


@runtime_checkable
class Terms(Protocol):
    """Contributes global terms (a part made of several)."""

    def global_terms(self) -> Sequence[GlobalTerm]: ...


@runtime_checkable
class Integrator(Protocol):
    """Is time-stepped state: prepared for a step of size h, updated when the step is
    accepted, restored when it is rejected."""

    def prepare(self, h: float) -> None: ...
    def update(self) -> None: ...
    def restore(self) -> None: ...


@runtime_checkable
class Integrated(Protocol):
    """Has time-stepped state (e.g. the generalized-alpha state of its unknowns)."""

    def time_integrators(self) -> Sequence[Integrator]: ...


@runtime_checkable
class TimeDependent(Protocol):
    """Has data that depend on time, set before each step to their values at t_new."""

    def set_time(self, t: float) -> None: ...


@runtime_checkable
class AfterStep(Protocol):
    """Has work to do after each accepted step."""

    def after_step(self, t: float) -> None: ...


@runtime_checkable
class StepLimiter(Protocol):
    """Bounds the step: the largest step the trial state admits."""

    def max_step(self) -> float: ...


@runtime_checkable
class StepForecast(Protocol):
    """Bounds an adaptive run's next step from the accepted state."""

    def next_step(self) -> float: ...


class PlateDynamics:
    """A plate in a dynamic scene: its positions r with the generalized-alpha state and the
    equations of motion of Eq. (17) (with ``gravity``, a UFL vector, if given)."""

    def __init__(self, plate: Plate, params: AlphaParameters, gravity=None) -> None:
        self.plate = plate
        self.alpha = GeneralizedAlpha(plate.r, params)
        self.gravity = gravity

    def residual_fields(self) -> list[tuple[fem.Function, ufl.Form]]:
        return [(self.plate.r, self.plate.dynamic_residual(self.alpha.acceleration,
                                                           self.alpha.velocity, self.gravity))]

    def time_integrators(self) -> list[GeneralizedAlpha]:
        return [self.alpha]


class BodyDynamics:
    """A rigid body in a dynamic scene: its coordinates and equations of motion (``term``,
    the RigidBodyTerm the joints refer to), their generalized-alpha state, and its
    prescribed coordinates set at each step's time."""

    def __init__(self, term: RigidBodyTerm, params: AlphaParameters) -> None:
        self.term = term
        self.body = term.body
        self.alpha = self.body.integrate(params)
        self.arm = 1.0

    def global_terms(self) -> list[GlobalTerm]:
        return [self.term]

    def time_integrators(self) -> list:
        return [self.alpha]

    def set_time(self, t: float) -> None:
        held = set(self.body.prescribed)
        self.body.set_time(t)
        if set(self.body.prescribed) != held:   # a coordinate released
            self.set_error_arm(self.arm)

    def set_error_arm(self, arm: float) -> None:
        """Units of the local error estimate: a position in metres, an angle times ``arm``
        (m, the distance to the farthest point of the scene), a coordinate held at the
        step's time 0 (its path is given)."""
        self.arm = arm
        w = self.alpha.weights
        w[:3], w[3:] = 1.0, arm
        w[list(self.body.prescribed)] = 0.0


class Model:
    """The parts of a scene, each added once, and the Simulation built from their roles.

    ``params``: the generalized-alpha parameters (Eqs. 56-58) that :meth:`plate` and
    :meth:`body` give their parts."""

    def __init__(self, params: AlphaParameters) -> None:
        self.params = params
        self.parts: list = []
        self.bcs: list = []
        self.simulation: Simulation | None = None

    def add(self, part):
        """Add ``part`` (returned, for chaining); a part already in the model is refused."""
        if self.simulation is not None:
            raise RuntimeError("Model.add after finalize: the simulation is already built")
        if any(part is p for p in self.parts):
            raise ValueError(f"{_label(part)} is already in the model: add each part once "
                             "(its roles are found from what it implements)")
        if not any(isinstance(part, role) for role in _ROLES):
            raise TypeError(f"{_label(part)} has none of the roles of a model part "
                            f"({', '.join(r.__name__ for r in _ROLES)})")
        self.parts.append(part)
        return part

    def plate(self, plate: Plate, gravity=None) -> PlateDynamics:
        """Add ``plate`` with its generalized-alpha state (``PlateDynamics``)."""
        return self.add(PlateDynamics(plate, self.params, gravity))

    def body(self, term: RigidBodyTerm) -> BodyDynamics:
        """Add the rigid body of ``term`` with its generalized-alpha state."""
        return self.add(BodyDynamics(term, self.params))

    def fix(self, *bcs: fem.DirichletBC) -> None:
        """Dirichlet conditions of the fields (e.g. ``Plate.fix``)."""
        self.bcs += bcs

    # -- roles --------------------------------------------------------------------------
    def fields(self) -> list[tuple[fem.Function, ufl.Form]]:
        """(unknown, residual) of every part, in the order of addition."""
        return _unique([f for p in self.parts if isinstance(p, Fields)
                        for f in p.residual_fields()], "unknown field", key=lambda f: f[0])

    def terms(self) -> list[GlobalTerm]:
        """The global terms of every part, in the order of addition."""
        return _unique([t for p in self.parts for t in
                        (p.global_terms() if isinstance(p, Terms)
                         else [p] if isinstance(p, Term) else [])], "global term")

    def integrators(self) -> list:
        """The time-stepped states of every part, in the order of addition."""
        return _unique([i for p in self.parts for i in
                        (p.time_integrators() if isinstance(p, Integrated)
                         else [p] if isinstance(p, Integrator) else [])], "integrator")

    def before_step_hooks(self) -> list[Hook]:
        """``set_time`` of every time-dependent part."""
        return [p.set_time for p in self.parts if isinstance(p, TimeDependent)]

    def after_step_hooks(self) -> list[Hook]:
        """``after_step`` of every part with after-step work."""
        return [p.after_step for p in self.parts if isinstance(p, AfterStep)]

    def limiters(self) -> list:
        """Parts, terms and integrators that bound the step (Simulation drops repeats)."""
        return [o for o in (*self.parts, *self.terms(), *self.integrators())
                if isinstance(o, StepLimiter)]

    def forecasts(self) -> list:
        """Parts that bound an adaptive run's next step."""
        return [p for p in self.parts if isinstance(p, StepForecast)]

    def state_holders(self) -> list:
        """Parts with a state that are checkpointed neither as terms nor as integrators."""
        return [p for p in self.parts if isinstance(p, Stateful)
                and not isinstance(p, (Term, Integrator))]

    def finalize(self, t0: float = 0.0, prefix: str = "rftc_",
                 newton_options: dict | None = None,
                 coupling: str = "monolithic") -> Simulation:
        """Build the system and its Simulation; bring the time-dependent parts to t0 and do
        the after-step work once for the initial state (e.g. c_s of the initial
        configuration). ``coupling="monolithic"``: one Newton solve of every unknown per
        step (Eq. 69); ``"staggered"``: the :class:`Lagged` parts' fields first (Newton
        prefix ``<prefix>heat_``), then the rest with them fixed."""
        if self.simulation is not None:
            raise RuntimeError("Model.finalize called twice")
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {COUPLINGS}, got {coupling!r}")
        fields = self.fields()
        first = [] if coupling == "monolithic" else [
            f for p in self.parts if isinstance(p, Lagged) for f in p.lagged_fields()]
        rest = [f for f in fields if not any(f[0] is g[0] for g in first)]
        system = MonolithicSystem([u for u, _ in rest], [F for _, F in rest], self.bcs,
                                  global_terms=self.terms())
        stages = None
        if first:
            lagged = MonolithicSystem([u for u, _ in first], [F for _, F in first])
            stages = [NewtonSolver(lagged, prefix=prefix + "heat_"),
                      NewtonSolver(system, prefix=prefix, options=newton_options)]
        sim = Simulation(system, self.integrators(), before_step=self.before_step_hooks(),
                         after_step=self.after_step_hooks(), prefix=prefix,
                         newton_options=newton_options, stages=stages,
                         limiters=self.limiters(), forecasts=self.forecasts(),
                         state_holders=self.state_holders())
        self._set_error_arms(sim.comm)
        for hook in sim.before_step:
            hook(t0)
        for hook in sim.after_step:
            hook(t0)
        self.simulation = sim
        return sim

    def _set_error_arms(self, comm) -> None:
        """Each body's arm for its angles' local error: the largest distance from it to a
        node of the plates; in a scene without plates 1 m (the tolerance then reads as rad too)."""
        nodes = [p.plate.r.x.array.reshape(-1, 3)[p.alpha.weights[::3] == 1.0]
                 for p in self.parts if isinstance(p, PlateDynamics)]
        nodes = np.concatenate(nodes) if nodes else np.zeros((0, 3))
        for p in self.parts:
            if isinstance(p, BodyDynamics):
                local = np.linalg.norm(nodes - p.body.q[:3], axis=1).max(initial=0.0)
                p.set_error_arm(max(comm.allreduce(local, op=MPI.MAX), 1.0))


_ROLES = (Fields, Term, Terms, Integrator, Integrated, TimeDependent, AfterStep, StepLimiter,
          StepForecast, Lagged, Stateful)
COUPLINGS = ("monolithic", "staggered")


def _label(part) -> str:
    name = getattr(part, "name", None)
    return f"{type(part).__name__} {name!r}" if isinstance(name, str) else type(part).__name__


def _unique(items: list, what: str, key=lambda x: x) -> list:
    """``items``, refusing one contributed twice (by two parts)."""
    for k, item in enumerate(items):
        if any(key(item) is key(other) for other in items[:k]):
            raise ValueError(f"{what} {_label(key(item))} is contributed by two parts of the "
                             "model")
    return items
