"""Run a scene with the output contract of DESIGN.md section 5.

``run_scene`` steps a Simulation and writes, as it goes: ``summary.json`` with status
"running" first, ``probes.csv`` (every step), ``fields.xdmf`` (every ``write_every`` steps),
and at the end -- also when the run stops early or raises -- the final ``summary.json``
(status "completed" or "stopped: <why>") and the probe plots (titled "stopped at t = ..."
when the run did not reach t_end). After the first step, PETSc options of the command line
that no solver used are an error (:func:`cli.check_petsc_options_used`).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from dolfinx import common
from mpi4py import MPI

from . import cli, io, profiling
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
    sample: Callable[[], object]           # values in probe_names order (rank 0) or None
    plates: Sequence = ()
    plots: Sequence[Plot] = ()
    switches: dict = field(default_factory=dict)
    scalars: dict = field(default_factory=dict)  # plate name -> {field name: UFL expr}
    picture_times: Sequence[float] = ()
    picture: Callable[[float, Path], None] | None = None  # collective: writes a PNG


def run_scene(scene: str, sim: Simulation, output: SceneOutput, out: Path, t_end: float,
              dt: float, dofs: int, write_every: int = 1, progress: bool = True,
              t0: float = 0.0, extra_summary: Callable[[], dict] | None = None,
              dt_min: float | None = None, tol: float | None = None) -> dict:
    """Run ``sim`` from t0 to t_end writing the contract outputs into ``out``; ``dt_min``:
    smallest retried step (``Simulation.run``'s default when None); ``tol``: local error
    tolerance of the adaptive step ([55]; dt is then the largest step), None: fixed dt."""
    comm = MPI.COMM_WORLD
    out = Path(out)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    head = {"scene": scene, "status": "running", "dofs": int(dofs), "t_start": t0,
            "t_end": t_end, "dt": dt, "tol": tol, "mpi_ranks": comm.size, **output.switches}
    io.write_summary(out / "summary.json", head)
    csv = io.ProbeCSV(out / "probes.csv", output.probe_names)
    start = time.perf_counter()
    fields = io.FieldsXDMF(out / "fields.xdmf", output.plates, output.scalars, comm) \
        if output.plates else None
    counter = {"n": 0}
    pending = sorted(output.picture_times) if output.picture is not None else []

    def record(t: float) -> None:
        with common.Timer("~rftc: output"):
            csv.write(t, output.sample())
            if fields is not None and counter["n"] % write_every == 0:
                fields.write(t)
            counter["n"] += 1
            if counter["n"] == 2:  # every solver has solved once: a typo shows up now
                cli.check_petsc_options_used()
            while pending and t >= pending[0] - 1e-9 * max(1.0, abs(t)):
                output.picture(t, out / f"picture_t{pending.pop(0):g}.png")

    previous_after = sim.after_step

    def after(t: float) -> None:
        previous_after(t)
        record(t)

    sim.after_step = after
    bar = None
    if progress and comm.rank == 0:
        from tqdm import tqdm
        bar = tqdm(total=t_end - t0, unit="s", desc=scene,
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.4g}/{total:.4g} s "
                              "[{elapsed}<{remaining}]")
    summary: dict = {}
    profiling.start()
    timers0 = profiling.breakdown()
    try:
        record(t0)
        stats = sim.run(t0, t_end, dt, dt_min=dt_min, tol=tol,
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
                   "newton_iterations": stats.newton_iterations,
                   "max_newton_iterations": stats.max_newton_iterations,
                   "t_end_reached": stats.t,
                   "dt_min_used": stats.dt_min if stats.steps else None,
                   "wall_time_s": time.perf_counter() - start}
        parts = profiling.since(timers0)
        summary["timings_rank0"] = parts
        summary["step_cost"] = profiling.step_cost(parts, stats.steps, summary["wall_time_s"])
        if extra_summary is not None:
            summary.update(extra_summary())
        io.write_summary(out / "summary.json", summary)
        stopped = None if stats.status == "completed" else stats.t
        if comm.rank == 0 and csv.rows:
            for p in output.plots:
                io.plot_probes(out / "probes.csv", out / p.filename, p.columns, p.title,
                               p.ylabels, stopped_at=stopped)
    return summary
