"""The scene model (rftc_fem/model.py): each part added once, its roles found from what it
implements, the Simulation equal to one assembled by hand."""
import json

import numpy as np
import pytest
from mpi4py import MPI

from forms.plate import PlateMaterial
from rftc_fem import checkpoint
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.model import Model
from rftc_fem.plate import Plate, rectangle
from rftc_fem.probes import PlateProbes
from rftc_fem.runner import SceneOutput, Stepping, run_scene
from rftc_fem.simulation import Simulation
from rftc_fem.spacecraft import hub_and_array

MAT = PlateMaterial(E=1e9, nu=0.3, rho=10.0, thickness=0.01)


class Recorder:
    """A part with every role but the fields and terms: counts what the model does."""

    name = "recorder"

    def __init__(self, limit: float = np.inf) -> None:
        self.calls = {"prepare": 0, "update": 0, "restore": 0, "set_time": 0, "after_step": 0}
        self.limit = limit
        self.value = np.zeros(1)

    def prepare(self, h: float) -> None:
        self.calls["prepare"] += 1

    def update(self) -> None:
        self.calls["update"] += 1
        self.value += 1.0

    def restore(self) -> None:
        self.calls["restore"] += 1

    def set_time(self, t: float) -> None:
        self.calls["set_time"] += 1

    def after_step(self, t: float) -> None:
        self.calls["after_step"] += 1

    def max_step(self) -> float:
        return self.limit

    def state(self) -> dict:
        return {"value": self.value}

    def set_state(self, state: dict) -> None:
        self.value[:] = state["value"]


def clamped_plate(scene: Model) -> Plate:
    plate = Plate(rectangle(MPI.COMM_WORLD, 1.0, 0.2, 2, 1), MAT)
    scene.plate(plate)
    scene.fix(plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0))))
    return plate


def test_part_with_several_roles_is_stepped_once():
    """Integrator, time-dependent, after-step work, step limiter, state: one part, added
    once, is prepared and updated once per step, its hooks run once per step (and once at
    finalize for t0), and it is checkpointed once."""
    scene = Model(AlphaParameters(0.8))
    clamped_plate(scene)
    part = scene.add(Recorder())
    sim = scene.finalize()
    assert part.calls == {"prepare": 0, "update": 0, "restore": 0, "set_time": 1,
                          "after_step": 1}
    assert sum(it is part for it in sim.integrators) == 1
    assert sum(o is part for o in sim.limiters) == 1
    assert not sim.state_holders            # checkpointed as an integrator
    assert sum(h is part for h in checkpoint.holders(sim).values()) == 1
    st = sim.run(0.0, 0.3, 0.1)
    assert st.steps == 3 and st.rejected_steps == 0
    assert part.calls == {"prepare": 3, "update": 3, "restore": 0, "set_time": 4,
                          "after_step": 4}


def test_step_limiter_part_limits_the_step():
    """A part whose max_step is h/2 makes the first step rejected and retried at h/2."""
    scene = Model(AlphaParameters(0.8))
    clamped_plate(scene)
    part = scene.add(Recorder(limit=0.05))
    st = scene.finalize().run(0.0, 0.1, 0.1)
    assert st.limited_steps == 1 and st.steps == 2
    assert part.calls["restore"] == 1 and part.calls["update"] == 2


class Forecast:
    """A part that allows an adaptive run no step longer than ``limit``."""

    name = "forecast"

    def __init__(self, limit: float) -> None:
        self.limit = limit

    def next_step(self) -> float:
        return self.limit


def test_forecast_part_bounds_the_adaptive_steps_only():
    """A part with next_step() = 0.02 s: an adaptive run (tol) takes no longer step and counts
    the steps it shortened, none rejected for it; a fixed-step run ignores it."""
    scene = Model(AlphaParameters(0.8))
    clamped_plate(scene)
    scene.add(Forecast(0.02))
    sim = scene.finalize()
    assert len(sim.forecasts) == 1
    st = sim.run(0.0, 0.5, 0.1, tol=1.0)
    assert st.dt_max <= 0.02 * (1 + 1e-12) and st.forecast_steps > 0
    assert st.limited_steps == 0 and st.t == pytest.approx(0.5)
    fixed = Model(AlphaParameters(0.8))
    clamped_plate(fixed)
    fixed.add(Forecast(0.02))
    st = fixed.finalize().run(0.0, 0.3, 0.1)
    assert (st.steps, st.forecast_steps, st.dt_max) == (3, 0, pytest.approx(0.1))


def test_summary_counts_limited_steps(tmp_path):
    """summary.json splits the rejected steps: the one redone at the part's step limit."""
    scene = Model(AlphaParameters(0.8))
    plate = clamped_plate(scene)
    scene.add(Recorder(limit=0.05))
    probes = PlateProbes(plate.mesh, {"P": (1.0, 0.1)}, {"w": plate.r[2] - plate.R[2]})
    run = run_scene("test/limited", scene.finalize(), SceneOutput(probes.names, probes.sample),
                    tmp_path, Stepping(0.1, 0.1), plate.num_dofs, progress=False)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s == run.summary and s["status"] == "completed"
    assert (s["steps"], s["rejected_steps"], s["limited_steps"], s["error_rejections"]) == \
        (2, 1, 1, 0)


def test_same_part_twice_is_refused():
    scene = Model(AlphaParameters(0.8))
    part = scene.add(Recorder())
    with pytest.raises(ValueError, match="Recorder 'recorder' is already in the model"):
        scene.add(part)


def test_shared_term_and_roleless_part_are_refused():
    """A term contributed by two parts (the rigid body's term added on its own and with its
    dynamics) and a part with no role are errors that name them."""
    sc = hub_and_array(MPI.COMM_WORLD, MAT, 1.0, 0.2, nx=2, ny=1)
    scene = Model(AlphaParameters(0.8))
    scene.plate(sc.plate)
    scene.body(sc.hub_term)
    scene.add(sc.hub_term)
    with pytest.raises(ValueError, match="RigidBodyTerm is contributed by two parts"):
        scene.finalize()
    with pytest.raises(TypeError, match="has none of the roles"):
        scene.add(object())


def test_model_equals_hand_assembled_simulation():
    """Hub with a prescribed rotation and a clamped array: the Model's simulation steps to
    the same state, bit for bit, as the Simulation assembled from the low-level API."""
    def motion(hub):
        hub.prescribe(4, lambda t: 0.5 * t * t)

    def by_hand():
        sc = hub_and_array(MPI.COMM_WORLD, MAT, 1.0, 0.2, nx=2, ny=1)
        motion(sc.hub)
        params = AlphaParameters(0.8)
        alpha = GeneralizedAlpha(sc.plate.r, params)
        system = MonolithicSystem(
            [sc.plate.r], [sc.plate.dynamic_residual(alpha.acceleration, alpha.velocity)], [],
            global_terms=sc.terms)
        sim = Simulation(system, [alpha, sc.hub.integrate(params)], before_step=sc.hub.set_time)
        sc.hub.set_time(0.0)
        return sim, sc

    def by_model():
        sc = hub_and_array(MPI.COMM_WORLD, MAT, 1.0, 0.2, nx=2, ny=1)
        motion(sc.hub)
        scene = Model(AlphaParameters(0.8))
        scene.plate(sc.plate)
        scene.body(sc.hub_term)
        scene.add(sc.clamp)
        return scene.finalize(), sc

    states = []
    for build in (by_hand, by_model):
        sim, sc = build()
        sim.run(0.0, 0.05, 0.01)
        states.append((sc.plate.r.x.array - sc.plate.R.x.array, sc.hub.q.copy(),
                       sc.clamp.values()))
    assert np.abs(states[0][0]).max() > 1e-4 and states[0][1][4] > 1e-4   # it moved
    for a, b in zip(*states):
        assert np.array_equal(a, b)


def test_sampler_with_other_names_than_declared_is_refused():
    """run_scene's recorder takes a sampler's {name: value} in the declared order and refuses
    one whose names differ (a missing, extra or reordered probe)."""
    from rftc_fem.runner import _row
    assert _row({"a": 1.0, "b": 2.0}, ["a", "b"]) == [1.0, 2.0]
    assert _row(None, ["a", "b"]) is None                  # other ranks
    for wrong in ({"b": 2.0, "a": 1.0}, {"a": 1.0}, {"a": 1.0, "b": 2.0, "c": 3.0}):
        with pytest.raises(ValueError, match="the sampler returned the probes"):
            _row(wrong, ["a", "b"])
