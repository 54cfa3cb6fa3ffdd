"""The satellite of Sec. 7.1 (Table 1) run from the parsed command line of
:func:`rftc_fem.options.add_satellite_arguments`: the scene of ``spacecraft.satellite``, its
outputs (probes, fields with the temperatures and c_s, pictures) and its model switches.
Shared by the free-floating satellite (Secs. 7.1.1-7.1.2) and the maneuver (Sec. 7.1.3)."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from mpi4py import MPI

from . import options
from .pictures import PlateSampler, render
from .runner import Plot, Run, SceneOutput, Stepping, run_scene
from .spacecraft import satellite
from .thermal import HeatModel, Sun


def run(args: argparse.Namespace, out: Path, scene: str, plots: Sequence[Plot],
        prescribed_motion: Callable | None = None, release_at: float | None = None,
        picture_times: Sequence[float] = (),
        extra: Callable[[dict[str, np.ndarray]], dict] | None = None) -> Run:
    """Build and run one satellite scene; ``prescribed_motion(t)``: the hub's (position,
    Cardan angles) (Sec. 7.1.3), None: free-floating; ``release_at``: the time after which
    the hub turns freely about y_c (``spacecraft.satellite``); ``extra``: the caller's summary
    entries from the probe history (runner.run_scene). The summary also holds the largest
    clamp residual max |Phi| (Eqs. 49-52) of the run."""
    comm = MPI.COMM_WORLD
    sun = Sun(args.solar_flux, np.deg2rad(args.solar_angle), np.deg2rad(args.sun_azimuth))
    heat = HeatModel(model=args.model, material=options.thermal_material(args), sun=sun,
                     space=args.temperature_space, variant=args.heat_variant,
                     theta=args.theta, sun_rise=args.sun_rise,
                     coupling=args.coupling)
    sat = satellite(comm, options.plate_material(args), heat, args.length, args.width,
                    args.nx, args.ny, rho_inf=args.rho_inf, prescribed_motion=prescribed_motion,
                    release_at=release_at, hub_mass=args.hub_mass,
                    hub_inertia=tuple(args.hub_inertia),
                    shadowing=args.shadow == "on", shadow_change=args.shadow_change,
                    membrane=args.membrane)
    plate = sat.parts.plate
    sampler = PlateSampler(plate, plate.von_mises(0.5 * plate.material.thickness))

    def picture(t: float, path: Path) -> None:
        hub = sat.parts.hub
        render(path, [sampler], [(hub.q[:3], (2.0, 2.0, 2.0), hub.rotation())],
               title=f"{scene} {args.model.upper()}  t = {t:.1f} s",
               scalar_name="von Mises top (Pa)")

    def summary(history: dict[str, np.ndarray]) -> dict:
        return {"max_constraint_residual": float(np.nanmax(np.abs(history["clamp.residual"]))),
                **(extra(history) if extra is not None else {})}

    output = SceneOutput(
        probe_names=sat.probe_names, sample=sat.sample, plates=[plate],
        picture_times=picture_times, picture=picture,
        scalars={plate.name: {**sat.thermal.quantities(), **(
            {"c_s": sat.thermal.shadow} if sat.shadow is not None else {})}},
        plots=plots,
        switches={"model": args.model, "solar_angle_deg": args.solar_angle,
                  "specific_heat": args.specific_heat, "damping": args.damping,
                  "nx": args.nx, "ny": args.ny, "membrane": args.membrane,
                  "rho_inf": args.rho_inf,
                  "heat_variant": args.heat_variant, "theta": args.theta,
                  "shadow": args.shadow, "shadow_change": args.shadow_change,
                  "sun_rise_s": args.sun_rise, "coupling": args.coupling,
                  "hub_mass": args.hub_mass, "hub_released_at": release_at,
                  "hub_inertia": list(args.hub_inertia),
                  "temperature_space": sat.thermal.space_name if sat.thermal.enabled else None,
                  "sun_direction": sun.direction})
    return run_scene(scene, sat.simulation, output, out,
                     Stepping.from_args(args), sat.dofs,
                     write_every=args.write_every, progress=not args.no_progress, args=args,
                     extra=summary)
