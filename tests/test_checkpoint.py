"""Checkpoint and restart (rftc_fem/checkpoint.py): a restarted run is the uninterrupted run.

The reference is the same scene run without a stop: every probe value and every array of
the final state (unknowns, integrator and contact history, c_s, loop state, run counters,
probe rows) must be equal, ==, not close. A restart that drops one piece of the state (the
contact history) must differ, so that the comparison can see a missing piece.
"""
from __future__ import annotations

import argparse
import json
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import ufl
from mpi4py import MPI

import contact_case as cc
from conftest import ROOT, SCRIPTS, run_script
from forms.contact import ContactLaw
from rftc_fem import checkpoint
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.contact import Contact, ContactPair, RigidSurface
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.plate import Plate, rectangle
from rftc_fem.script_runs import child_env
from rftc_fem.simulation import Simulation

DEPLOY = ["--quick", "--no-progress", "--pictures", "--contact", "on", "--thermal", "on",
          "--shadow", "on"]
# Newton limited to 3 iterations: steps are rejected, halved and grown again, so the loop
# state (step size, growth counter) matters
SATELLITE = ["--quick", "--no-progress", "--pictures", "-rftc_snes_max_it", "2"]
# MUMPS distributed over ranks schedules its work dynamically: two identical 2-rank runs
# differ in the last bits (README "Checkpoint and restart"). Each rank factoring the whole
# matrix with sequential MUMPS makes a parallel run reproducible, so its restart comparable
PARALLEL_LU = ["-rftc_pc_type", "redundant", "-rftc_redundant_pc_type", "lu",
               "-rftc_redundant_pc_factor_mat_solver_type", "mumps",
               "-rftc_redundant_mat_mumps_icntl_14", "200"]


def _solver(ranks: int) -> list[str]:
    return PARALLEL_LU if ranks > 1 else []


def _final_state(out) -> dict:
    """Arrays of the newest checkpoint in out/checkpoint, all ranks: {(rank, key): array}."""
    path = checkpoint.resolve(out / "checkpoint")
    header = json.loads((path / checkpoint.HEADER).read_text())
    arrays = {}
    for r in range(header["ranks"]):
        with np.load(path / f"rank{r}.npz") as d:
            arrays.update({(r, k): d[k] for k in d.files})
    return header, arrays


def _assert_same_state(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    differ = [k for k in a if not (a[k].shape == b[k].shape and
                                   np.array_equal(a[k], b[k], equal_nan=True))]
    assert not differ, f"arrays differ: {differ[:5]}"


def _restart_matches(tmp_path, script: str, args: list[str], ranks: int, t_stop: float,
                     stop_every: int, every: int, t_end: float) -> dict:
    """Uninterrupted run A; run B to t_stop with a checkpoint every ``stop_every`` steps;
    restart C from B's last checkpoint to t_end: C's probes.csv and final state == A's."""
    a, b = tmp_path / "a", tmp_path / "b"
    run_script(script, *args, "--t-end", str(t_end), "--checkpoint-every", str(every),
               "--out", str(a), ranks=ranks)
    run_script(script, *args, "--t-end", str(t_stop), "--checkpoint-every", str(stop_every),
               "--out", str(b), ranks=ranks)
    ck, _ = _final_state(b)
    assert 0.0 < ck["t"] < t_stop  # a full step, not the last one cut to t_stop
    run_script(script, *args, "--t-end", str(t_end), "--checkpoint-every", str(every),
               "--out", str(b), "--restart", str(b / "checkpoint"), ranks=ranks)
    text_a = (a / "probes.csv").read_text()
    text_b = (b / "probes.csv").read_text()
    assert len(text_a.splitlines()) > 5
    assert text_a == text_b  # every probe, every step, bit for bit
    ha, sa = _final_state(a)
    hb, sb = _final_state(b)
    assert ha["step"] == hb["step"] and ha["t"] == hb["t"] == pytest.approx(t_end)
    _assert_same_state(sa, sb)
    summary = json.loads((b / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["steps"] == json.loads((a / "summary.json").read_text())["steps"]
    assert summary["restart"]["step"] == ck["step"]
    return summary


@pytest.mark.slow
@pytest.mark.parametrize("ranks", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_deployment_restart_is_bit_for_bit(tmp_path, ranks):
    """Quick deployment, contact, heat and shadow on: stop after step 7, restart from the
    checkpoint of step 4, run to step 10. On 2 ranks also: a restart on 1 rank or with
    another argument is refused."""
    summary = _restart_matches(tmp_path, "deploy_array", DEPLOY + _solver(ranks), ranks,
                               t_stop=0.7, stop_every=4, every=5, t_end=1.0)
    b = tmp_path / "b"
    assert summary["restart"]["fields"] == "fields_restart1.xdmf"
    times = {float(v) for v in re.findall(r'Time Value="([^"]+)"',
                                          (b / "fields_restart1.xdmf").read_text())}
    assert times and min(times) > summary["restart"]["t"]
    _, state = _final_state(b)
    shadow = [v for (r, k), v in state.items() if k.startswith("holder0:")]
    assert any(np.any(s == 0.0) for s in shadow)  # c_s: some nodes in the shadow
    if ranks == 2:
        _assert_refused(tmp_path, b / "checkpoint", DEPLOY + _solver(ranks))


def _assert_refused(tmp_path, ckdir, args: list[str]) -> None:
    """A restart on other ranks or with other arguments: one clear line, no --out."""
    for ranks, extra, words in ((1, [], "2 MPI rank(s), this run has 1"),
                                (2, ["--theta0", "3"], "arguments differ")):
        new = tmp_path / f"refused{ranks}"
        proc = run_script("deploy_array", *args, *extra, "--out", str(new), "--restart",
                          str(ckdir), ranks=ranks, check=False)
        assert proc.returncode != 0
        assert words in proc.stderr
        assert not new.exists()


@pytest.mark.slow
@pytest.mark.parametrize("ranks", [1, pytest.param(2, marks=pytest.mark.mpi)])
def test_satellite_restart_with_rejected_steps_is_bit_for_bit(tmp_path, ranks):
    """Quick satellite with rejected and regrown steps: restart from the last checkpoint
    (every 9 steps) before t = 1 s, run to 2 s."""
    summary = _restart_matches(tmp_path, "satellite_array", SATELLITE + _solver(ranks),
                               ranks, t_stop=1.0, stop_every=9, every=1, t_end=2.0)
    assert summary["rejected_steps"] > 0


@pytest.mark.slow
def test_adaptive_satellite_restart_is_bit_for_bit(tmp_path):
    """Quick satellite with the adaptive step (--tol): the step sizes and the temperatures'
    past states of the error estimate come back from the checkpoint."""
    summary = _restart_matches(tmp_path, "satellite_array",
                               ["--quick", "--no-progress", "--pictures", "--tol", "1e-4"], 1,
                               t_stop=0.5, stop_every=9, every=1, t_end=1.0)
    assert summary["dt_min_used"] < summary["dt"] / 32     # the adaptive start


@pytest.mark.slow
def test_sigkill_leaves_a_loadable_checkpoint(tmp_path):
    """A run killed (SIGKILL) while it writes checkpoints every step: the last complete one
    loads, and a restart from it matches the uninterrupted run."""
    a, k = tmp_path / "a", tmp_path / "k"
    run_script("deploy_array", *DEPLOY, "--checkpoint-every", "5", "--out", str(a))
    env = child_env()
    cmd = [sys.executable, str(SCRIPTS / "deploy_array.py"), *DEPLOY, "--t-end", "5",
           "--checkpoint-every", "1", "--out", str(k)]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    ckdir = k / "checkpoint"
    deadline = time.monotonic() + 300.0
    try:  # after two complete checkpoints, kill as soon as the next one is being written
        while time.monotonic() < deadline and proc.poll() is None:
            names = [p.name for p in ckdir.glob("*")] if ckdir.exists() else []
            done = [n for n in names if n.startswith("step_")]
            if done and max(done) >= "step_00000002" and (
                    any(n.startswith(".step_") for n in names) or max(done) >= "step_00000005"):
                break
            time.sleep(0.001)
        assert proc.poll() is None, "the run ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    ck = checkpoint.load(ckdir, MPI.COMM_SELF)
    assert 2 <= ck.header["step"] < 10
    assert ck.arrays["simulation"]["stats_steps"] == ck.header["step"]
    run_script("deploy_array", *DEPLOY, "--checkpoint-every", "5", "--out", str(k),
               "--restart", str(ckdir))
    assert (a / "probes.csv").read_text() == (k / "probes.csv").read_text()
    _assert_same_state(_final_state(a)[1], _final_state(k)[1])


# -- the contact history, in process ----------------------------------------------------------
def _sliding_plate():
    """A plate sliding (mu = 0.3) down a plane inclined at tan = 0.5 with a lateral
    velocity, as in tests/contact_case.py: every contact point active and slipping."""
    th = float(np.arctan(0.5))
    ground = cc.fixed_body("ground", angles=(0.0, th, 0.0))
    A = ground.body.rotation()
    h = cc.MAT.thickness
    delta = cc.MAT.rho * h * cc.G * np.cos(th) / cc.EPS
    Au = ufl.as_matrix(A.tolist())
    plate = Plate(rectangle(MPI.COMM_WORLD, cc.SIDE, cc.SIDE, 2, 2), cc.MAT, name="plate",
                  initial=lambda X: ufl.dot(Au, ufl.as_vector([X[0], X[1], h / 2 - delta])))
    contact = Contact([plate, RigidSurface.plane(ground)],
                      [ContactPair("plate", "ground", ContactLaw(cc.EPS, cc.EPS, 0.3))])
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(0.8))
    alpha.set_initial(velocity=cc.set_velocity(plate, 0.05 * A[:, 1]))
    F = plate.dynamic_residual(alpha.acceleration, alpha.velocity,
                               gravity=ufl.as_vector([0.0, 0.0, -cc.G]))
    system = MonolithicSystem([plate.r], [F], [], global_terms=[ground, contact])
    return Simulation(system, [alpha, contact], prefix="rftc_checkpoint_")


def _state(sim) -> dict:
    return {(name, k): np.array(v) for name, obj in checkpoint.holders(sim).items()
            for k, v in obj.state().items()}


def test_contact_history_round_trip(tmp_path):
    """Sliding contact: stop after 6 steps with a checkpoint at step 4, restore it into a
    new scene, run to step 10: the state equals the uninterrupted run's; without the
    contact history it does not."""
    dt, t_end = 0.005, 0.05
    sim = _sliding_plate()
    sim.run(0.0, t_end, dt)
    reference = _state(sim)

    sim = _sliding_plate()
    writer = checkpoint.Writer(tmp_path, checkpoint.Schedule(steps=4), {"arguments": {}})
    parts = checkpoint.holders(sim)

    def after(t):
        if writer.due(sim.stats.steps):
            writer.write(parts, t, sim.stats.steps, {"restarts": 0})

    sim.after_step.append(after)
    sim.run(0.0, 0.03, dt)
    ck = checkpoint.load(tmp_path)
    assert ck.header["step"] == 4
    history = ck.arrays["integrator1"]
    assert history["0.slipping"].all() and np.abs(history["0.f_t"]).max() > 0.1

    sim = _sliding_plate()
    checkpoint.restore(checkpoint.holders(sim), ck)
    sim.run(0.0, t_end, dt, resume=True)
    restarted = _state(sim)
    assert restarted.keys() == reference.keys()
    assert all(np.array_equal(reference[k], restarted[k], equal_nan=True) for k in reference)

    sim = _sliding_plate()  # the same, but the contact history left at its initial state
    parts = checkpoint.holders(sim)
    del parts["integrator1"]
    checkpoint.restore(parts, ck, caller=("integrator1",))
    sim.run(0.0, t_end, dt, resume=True)
    forgetful = _state(sim)
    assert not np.array_equal(reference[("system0", "u0")], forgetful[("system0", "u0")])


@pytest.mark.parametrize("text, expected", [("200", checkpoint.Schedule(steps=200)),
                                            ("300s", checkpoint.Schedule(seconds=300.0)),
                                            ("0.5s", checkpoint.Schedule(seconds=0.5))])
def test_schedule_parses_steps_and_seconds(text, expected):
    assert checkpoint.Schedule.parse(text) == expected


@pytest.mark.parametrize("text", ["0", "-3", "2.5", "s", "0s", "infs", "nans", "ten"])
def test_schedule_refuses_bad_values(text):
    with pytest.raises(Exception, match="positive number of steps"):
        checkpoint.Schedule.parse(text)


def test_wall_time_schedule_follows_the_clock(tmp_path):
    """``Ns``: due once N seconds of wall time have passed since the last checkpoint."""
    assert not checkpoint.Writer(tmp_path, checkpoint.Schedule(seconds=3600.0), {}).due(1)
    writer = checkpoint.Writer(tmp_path, checkpoint.Schedule(seconds=0.05), {})
    time.sleep(0.06)
    assert writer.due(1)
    every = checkpoint.Writer(tmp_path, checkpoint.Schedule(steps=3), {})
    assert [every.due(n) for n in range(1, 7)] == [False, False, True, False, False, True]


def test_restart_may_change_solver_options_but_not_the_model(tmp_path):
    """check_arguments: another PETSc option (Newton strategy) is returned as a difference to
    warn about; another model argument is refused with a line naming it."""
    saved = {"theta0": 2.0, "petsc": {"rftc_snes_rtol": "1e-10"}}
    ck = checkpoint.Checkpoint(tmp_path, {"arguments": saved}, {})
    same = checkpoint.check_arguments(ck, {"theta0": 2.0, "petsc": {"rftc_snes_rtol": "1e-10"}})
    assert same == []
    solver = checkpoint.check_arguments(
        ck, {"theta0": 2.0, "petsc": {"rftc_snes_rtol": "1e-10", "rftc_jacobian_reuse": "no"}})
    assert solver == ["-rftc_jacobian_reuse no (checkpoint: (unset))"]
    with pytest.raises(checkpoint.CheckpointError, match="theta0 = 3.0"):
        checkpoint.check_arguments(ck, {"theta0": 3.0, "petsc": {"rftc_snes_rtol": "1e-10"}})


def test_restart_arguments_leave_out_where_and_how_output_is_written(tmp_path):
    """Options.from_args: --overwrite (a new output directory cleared first) and --traceback
    change no number of the run, so a restart may differ in them."""
    run = {"theta0": 2.0, "out": "a", "overwrite": False, "traceback": False}
    saved = checkpoint.Options.from_args(argparse.Namespace(**run)).arguments
    ck = checkpoint.Checkpoint(tmp_path, {"arguments": saved}, {})
    again = {**run, "out": "b", "overwrite": True, "traceback": True}
    assert checkpoint.check_arguments(
        ck, checkpoint.Options.from_args(argparse.Namespace(**again)).arguments) == []
