"""Run a scene with the outputs of the README's "What a run writes".

``run_scene`` steps a Simulation and writes, as it goes: ``summary.json`` with status
"running" first, ``probes.csv`` (every step), ``fields.xdmf`` (every ``write_every`` steps),
with ``--checkpoint-every`` checkpoints in ``checkpoint/`` (rftc_fem/checkpoint.py), and at
the end -- also when the run stops early or raises -- the final ``summary.json`` (status
"completed" or "stopped: <why>") and the probe plots (titled "stopped at t = ..." when the
run did not reach t_end). After the first step, PETSc options of the command line that no
solver used are an error (:func:`cli.check_petsc_options_used`). It returns the run as data
(:class:`Run`: the summary and the probe history as arrays), and a scene's own summary
entries, computed from that history by its ``extra``, go into the one final summary.json.

A run restarted from a checkpoint (``--restart DIR``) writes ``probes.csv`` anew: the rows
saved in the checkpoint (up to its time), then the new ones; its fields go to a new file
``fields_restart<N>.xdmf`` (N-th restart in the chain) from the checkpoint time on, so the
fields of the earlier segments stay as they were written.
"""
from __future__ import annotations

import argparse
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
from mpi4py import MPI
from tqdm import tqdm

from . import checkpoint, cli, io, profiling
from .simulation import Simulation

log = logging.getLogger(__name__)


@dataclass
class Plot:
    """One PNG of probe columns against time."""

    filename: str
    columns: Sequence[str]
    title: str = ""
    ylabels: Sequence[str] | None = None


@dataclass
class SceneOutput:
    """What a scene records: probe sampler, plates for XDMF, plots, model switches."""

    probe_names: Sequence[str]
    sample: Callable[[], Mapping[str, float] | None]  # {probe name: value} (rank 0) or None
    plates: Sequence = ()
    plots: Sequence[Plot] = ()
    switches: dict = field(default_factory=dict)
    scalars: dict = field(default_factory=dict)  # plate name -> {field name: UFL expr}
    picture_times: Sequence[float] = ()
    picture: Callable[[float, Path], None] | None = None  # collective: writes a PNG


class _OutputState:
    """The stateful part of run_scene's outputs (checkpoint): the probe rows so far (rank 0)
    and the number of records made (the XDMF cadence)."""

    def __init__(self, csv: io.ProbeCSV, counter: dict) -> None:
        self.csv, self.counter = csv, counter

    def state(self) -> dict:
        rows = np.array(self.csv.rows, dtype=float).reshape(-1, len(self.csv.names))
        return {"probes": rows, "records": np.int64(self.counter["n"])}

    def set_state(self, state: dict) -> None:
        for row in state["probes"]:
            self.csv.write(row[0], row[1:])
        self.counter["n"] = int(state["records"])


def _row(sample: Mapping[str, float] | None, names: Sequence[str]) -> list[float] | None:
    """The sampler's values in the order of the probe names (None off rank 0); a sampler
    whose names are not ``names`` is an error."""
    if sample is None:
        return None
    if list(sample) != list(names):
        raise ValueError(f"the sampler returned the probes {list(sample)}, the scene declared "
                         f"{list(names)}")
    return list(sample.values())


@dataclass(frozen=True)
class Stepping:
    """The time stepping of a run: from t0 to t_end with step dt; ``dt_min``: smallest
    retried step (``Simulation.run``'s default when None); ``tol``: local error tolerance of
    the adaptive step (m; dt is then the largest step), None: fixed dt; ``tol_temperature``:
    its temperature tolerance (K; None: by the temperatures' thermal strain)."""

    t_end: float
    dt: float
    t0: float = 0.0
    dt_min: float | None = None
    tol: float | None = None
    tol_temperature: float | None = None

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> "Stepping":
        """From a scene's --t-end, --dt, --tol and --tol-temperature."""
        return cls(args.t_end, args.dt, tol=args.tol, tol_temperature=args.tol_temperature)


@dataclass(frozen=True)
class Run:
    """A run as data: ``summary`` (what summary.json holds: status, steps, Newton counts,
    timings) and ``history`` (``probes.csv`` as {"t" or probe name: array})."""

    summary: dict
    history: dict[str, np.ndarray]

    @property
    def status(self) -> str:
        return self.summary["status"]


def _history(csv: io.ProbeCSV) -> dict[str, np.ndarray]:
    rows = np.array(csv.rows, dtype=float).reshape(-1, len(csv.names))
    return {name: rows[:, k] for k, name in enumerate(csv.names)}


def run_scene(scene: str, sim: Simulation, output: SceneOutput, out: Path, stepping: Stepping,
              dofs: int, *, write_every: int = 1, progress: bool = True,
              args: argparse.Namespace | None = None,
              extra: Callable[[dict[str, np.ndarray]], dict] | None = None) -> Run:
    """Run ``sim`` as ``stepping`` says, writing the contract outputs into ``out``; returns
    the run (summary and probe history, the same on every rank).

    ``extra(history)``: the scene's own summary entries computed from the probe history
    (rank 0, also when the run stops early), written with the rest in the one final
    ``summary.json``. ``args``: the script's parsed command line. Its ``--checkpoint-every``
    writes checkpoints into ``out/checkpoint``, ``--restart DIR`` continues from one; its
    other values identify the run in the checkpoint (a restart must repeat them)."""
    t_end, dt, t0 = stepping.t_end, stepping.dt, stepping.t0
    dt_min, tol, tol_t = stepping.dt_min, stepping.tol, stepping.tol_temperature
    comm = MPI.COMM_WORLD
    out = Path(out)
    start = time.perf_counter()
    opts = checkpoint.Options.from_args(args, scene=scene, dt=dt, tol=tol, dt_min=dt_min,
                                        tol_temperature=tol_t, t0=t0, dofs=int(dofs))
    stateful = checkpoint.holders(sim) if opts.every or opts.restart else {}
    ck = checkpoint.load(opts.restart, comm) if opts.restart is not None else None
    if ck is not None:  # refused before anything is written
        solver = checkpoint.check_arguments(ck, opts.arguments)
        if solver:
            log.warning("restart with other solver options than the checkpoint's: %s",
                        "; ".join(solver))
        if not t_end > ck.header["t"]:
            raise checkpoint.CheckpointError(
                f"--restart {ck.path}: the checkpoint is at t = {ck.header['t']:.6g} s, "
                f"--t-end {t_end:g} must be later")
        if ck.header["code_version"] != checkpoint.code_version():
            log.warning("restart with other code (%s) than the checkpoint's (%s)",
                        checkpoint.code_version(), ck.header["code_version"])
        checkpoint.restore(stateful, ck, caller=("output",))
    restarts = ck.header["restarts"] + 1 if ck is not None else 0
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    head = {"scene": scene, "status": "running", "dofs": int(dofs), "t_start": t0,
            "t_end": t_end, "dt": dt, "tol": tol, "tol_temperature": tol_t,
            "mpi_ranks": comm.size, **output.switches}
    io.write_summary(out / "summary.json", head)
    csv = io.ProbeCSV(out / "probes.csv", output.probe_names)
    counter = {"n": 0}
    state = _OutputState(csv, counter)
    if ck is not None:
        state.set_state(ck.arrays["output"])
    fields_file = f"fields_restart{restarts}.xdmf" if restarts else "fields.xdmf"
    fields = io.FieldsXDMF(out / fields_file, output.plates, output.scalars, comm) \
        if output.plates else None
    t_start = ck.header["t"] if ck is not None else t0
    pending = sorted(p for p in output.picture_times
                     if ck is None or p > t_start + 1e-9 * max(1.0, abs(t_start))) \
        if output.picture is not None else []
    steps0 = sim.stats.steps
    wall0 = ck.header["wall_time_s"] if ck is not None else 0.0
    ckwriter = None
    if opts.every is not None:
        ckwriter = checkpoint.Writer(out / "checkpoint", opts.every, {
            "scene": scene, "arguments": opts.arguments, "code_version": checkpoint.code_version(),
            "probe_names": list(output.probe_names)})
        stateful["output"] = state

    def record(t: float) -> None:
        with profiling.timed("output"):
            csv.write(t, _row(output.sample(), output.probe_names))
            if fields is not None and counter["n"] % write_every == 0:
                fields.write(t)
            counter["n"] += 1
            if counter["n"] == 2:  # every solver has solved once: a typo shows up now
                cli.check_petsc_options_used()
            while pending and t >= pending[0] - 1e-9 * max(1.0, abs(t)):
                output.picture(t, out / f"picture_t{pending.pop(0):g}.png")

    def after(t: float) -> None:
        record(t)
        if ckwriter is not None and ckwriter.due(sim.stats.steps):
            with profiling.timed("output"):
                ckwriter.write(stateful, t, sim.stats.steps, {
                    "restarts": restarts, "wall_time_s": wall0 + time.perf_counter() - start})

    sim.after_step.append(after)
    bar = None
    if progress and comm.rank == 0:
        bar = tqdm(total=t_end - t0, initial=t_start - t0, unit="s", desc=scene,
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} s "
                              "[{elapsed}<{remaining}]")
    summary: dict = {}
    profiling.start()
    timers0 = profiling.breakdown()
    try:
        if ck is None:
            record(t0)
        stats = sim.run(t0, t_end, dt, dt_min=dt_min, tol=tol, tol_temperature=tol_t,
                        resume=ck is not None,
                        progress=(lambda t: bar.update(t - t0 - bar.n)) if bar else None)
    except KeyboardInterrupt as err:  # Simulation.run says when; add by which signal
        if not sim.stats.status.startswith("stopped"):
            sim.stats.status = f"stopped: interrupted at t={sim.stats.t:.6g} s"
        sim.stats.status += f" by {err}" if str(err) else ""
        raise
    except Exception as err:  # leave readable outputs and say why
        sim.stats.status = (f"stopped: {err}" if isinstance(err, cli.UsageError)
                            else f"stopped: {type(err).__name__}: {err}")
        raise
    finally:
        if bar:
            bar.close()
        stats = sim.stats
        csv.close()
        summary = {**head, "status": stats.status,
                   "steps": stats.steps, "rejected_steps": stats.rejected_steps,
                   "limited_steps": stats.limited_steps,
                   "forecast_steps": stats.forecast_steps,
                   "error_rejections": stats.error_rejections,
                   "newton_iterations": stats.newton_iterations,
                   "max_newton_iterations": stats.max_newton_iterations,
                   "t_end_reached": stats.t,
                   "dt_min_used": stats.dt_min if stats.steps else None,
                   "wall_time_s": time.perf_counter() - start}
        parts = profiling.since(timers0)
        summary["timings_rank0"] = parts
        summary["step_cost"] = profiling.step_cost(parts, stats.steps - steps0,
                                                   summary["wall_time_s"])
        if ck is not None:
            summary["restart"] = {"from": str(ck.path), "t": t_start, "step": ck.header["step"],
                                  "restarts": restarts, "wall_time_before_s": wall0,
                                  "fields": fields_file}
        if ckwriter is not None:
            summary["checkpoints_written"] = ckwriter.written
        history = _history(csv) if comm.rank == 0 else {}
        if extra is not None and comm.rank == 0 and csv.rows:
            summary.update(extra(history))
        io.write_summary(out / "summary.json", summary)
        stopped = None if stats.status == "completed" else stats.t
        if comm.rank == 0 and csv.rows:
            for p in output.plots:
                io.plot_probes(history, out / p.filename, p.columns, p.title, p.ylabels,
                               stopped_at=stopped)
    return Run(comm.bcast(summary, root=0), comm.bcast(history, root=0))
