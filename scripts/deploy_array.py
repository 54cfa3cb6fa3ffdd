# # Deployment of a folded solar array in sunlight (paper Sec. 7.2; Figs. 20, 22, 24-28)
#
# One side of the array of Fig. 20: four panels (L^P = 5 m deployed, so 1.25 m x 1 m each,
# Table 1 material) stowed as a zig-zag with theta_0 = 2 deg between adjacent panels, hinged
# to each other and to the satellite (a fixed 2 m cube: its motion is controlled) along their
# y edges -- revolute joints r_A = r_B, (r_y)_A = (r_y)_B at the edge nodes with Lagrange
# multipliers (rftc_fem/hinges.py). Point B (hinge of panels 2|3) and the tip D move on
# straight guide wires; D is driven along x by d(t) of Eq. (55):
#
#     d = a_d t^2/2 + s0 (t < t1),  a_d t1^2/2 + a_d t1 (t - t1) + s0 (t < t2),
#     L^P - a_d (t3 - t)^2/2 (t < t3),  L^P after;   a_d = (L^P - s0)/(t1 t2)
#
# with t1, t2, t3 = 12, 108, 120 s (`--drive basic`), x0.5 (`fast`) or x1.5 (`slow`), the
# same final displacement (Fig. 27). Sunlight along -z (alpha_0 = 0) heats each panel (Sec. 4,
# RFTC: incidence from the deformed normal); c_s = the lit fraction of each node's footprint,
# shadowed by the other panels and the satellite (rftc_fem/shadow.py, configuration of the
# last step).
# All panel positions, temperatures and multipliers are solved in one Newton per step.
#
# ```
# python scripts/deploy_array.py                 # basic drive, thermal on, contact on, 200 s
# python scripts/deploy_array.py --contact off   # panels pass through each other (Fig. 24)
# python scripts/deploy_array.py --thermal off --drive slow
# python scripts/deploy_array.py --stowed face_desc  # panel 1 on the satellite face (s0 > 0)
# python scripts/deploy_array.py --strs off      # panel-panel contact only
# mpirun -n 2 python scripts/deploy_array.py --quick
# ```
#
# Geometry decisions (the paper's Fig. 20 is not in its text) are in docs/deployment.md.
# Probes: P = h_1, B = h_2, Q = h_3, D = tip (mid-width): x, z, u, v, w (r minus the deployed
# position), vx, T1; drive.d, drive.error (x_D - x_A - d), hinge.residual, wire.residual;
# with contact, sts.* / strs.* (total normal force, deepest penetration, active and slipping
# points; no strs.* with --strs off).
# fields.xdmf: the four panels on one mesh (cell array plate = k on panel k), displacement
# from the stowed configuration, von Mises top/bottom, T0, T1, c_s, contact_pressure (DG0,
# slave panels); pictures of the configuration at t = 30, 60, 90, 120, 200 s (Fig. 21).
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from mpi4py import MPI

from rftc_fem import cli, options
from rftc_fem.deployment import DRIVES, ArrayGeometry, ContactSettings, deployment
from rftc_fem.pictures import PlateSampler, render
from rftc_fem.runner import Plot, SceneOutput, Stepping, run_scene
from forms.contact import ContactLaw
from meshes import STOWED
from rftc_fem.thermal import HeatModel, Sun


def plots(thermal: bool, drive: str, contact: bool, strs: bool) -> list[Plot]:
    out = []
    if thermal:
        out.append(Plot("fig22_temperature_gradients.png", ["P.T1", "B.T1", "Q.T1"],
                        "Temperature gradients (Fig. 22)", ["T1 at P (K/m)", "T1 at B", "T1 at Q"]))
    out += [Plot("fig24_x_B_P.png", ["B.x", "P.x"], "x of B and P (Fig. 24)", ["x_B (m)", "x_P (m)"]),
            Plot("fig25_z_Q.png", ["Q.z"], "z of Q (Fig. 25a)", ["z_Q (m)"]),
            Plot("fig26_deflection_P.png", ["P.u", "P.v", "P.w"], "Deflection of P (Fig. 26)",
                 ["u (m)", "v (m)", "w (m)"]),
            Plot("fig27_drive.png", ["drive.d"], f"Drive d(t), {drive} (Fig. 27)", ["d (m)"]),
            Plot("fig28_P.png", ["P.x", "P.vx"], f"P in x, {drive} drive (Fig. 28)",
                 ["x_P (m)", "v_x at P (m/s)"]),
            Plot("constraints.png", ["hinge.residual", "wire.residual", "drive.error"],
                 "Constraint residuals", ["hinges max|Phi|", "wires max|Phi|", "x_D - d (m)"])]
    if contact and not strs:
        out.append(Plot("contact.png", ["sts.force", "sts.penetration", "sts.active",
                                        "sts.slipping"],
                        "Contact: panel-panel (STS) only",
                        ["STS |F_N| (N)", "STS penetration (m)", "STS active points",
                         "STS slipping points"]))
    elif contact:
        out.append(Plot("contact.png", ["sts.force", "strs.force", "sts.penetration",
                                        "strs.penetration", "sts.active", "sts.slipping"],
                        "Contact: panel-panel (STS) and panel-satellite (STRS)",
                        ["STS |F_N| (N)", "STRS |F_N| (N)", "STS penetration (m)",
                         "STRS penetration (m)", "STS active points", "STS slipping points"]))
    return out


def main(args: argparse.Namespace) -> dict:
    comm = MPI.COMM_WORLD
    plate_mat, heat_mat = options.plate_material(args), options.thermal_material(args)
    thermal = args.thermal == "on"
    model = args.model if thermal else "rfc"
    sun = Sun(args.solar_flux, np.deg2rad(args.solar_angle), np.deg2rad(args.sun_azimuth))
    # face_desc: panel 1's mid-surface h/2 off the satellite face x = 1 m
    face_gap = 0.5 * args.thickness if args.stowed == "face_desc" else 0.0
    geo = ArrayGeometry(length=args.length, width=args.width, n_panels=4,
                        theta0=np.deg2rad(args.theta0), stowed=args.stowed,
                        hinge_x=1.0 + face_gap)
    heat = HeatModel(model=model, material=heat_mat, sun=sun, space=args.temperature_space,
                     variant=args.heat_variant, theta=args.theta, sun_rise=args.sun_rise,
                     coupling=args.coupling)
    law = ContactLaw(eps_n=args.eps_n, eps_t=args.eps_t, mu_s=args.mu_s,
                     mu_d=args.mu_s if args.mu_d is None else args.mu_d)
    contact = ContactSettings(law, points=args.contact_points, strs_points=args.strs_points,
                              hinge_band=args.hinge_band,
                              strs=args.strs == "on") if args.contact == "on" else None
    scene = deployment(comm, plate_mat, heat, geo, contact, nx=args.nx, ny=args.ny,
                       drive_name=args.drive,
                       drive_times=tuple(args.drive_times) if args.drive_times else None,
                       rho_inf=args.rho_inf, shadowing=args.shadow == "on",
                       shadow_change=args.shadow_change,
                       satellite_mass=args.hub_mass, satellite_inertia=tuple(args.hub_inertia))
    scalars = {p.name: {} for p in scene.panels}
    for p, th in zip(scene.panels, scene.thermals):
        scalars[p.name].update(th.quantities())
        if scene.shadow is not None:
            scalars[p.name]["c_s"] = th.shadow  # Q1 Function, written as it is
    if scene.contact is not None:
        for p in scene.panels:
            if any(pair.slave == p.name for pair in scene.contact.pairs):
                scalars[p.name]["contact_pressure"] = scene.contact.pressure(p.name)
    samplers = [PlateSampler(p, p.von_mises(0.5 * p.material.thickness)) for p in scene.panels]

    def picture(t: float, path: Path) -> None:  # Fig. 21
        sat = scene.satellite
        render(path, samplers, [(sat.q[:3], (2.0, 2.0, 2.0), sat.rotation())],
               title=f"deployment ({args.drive}, contact {args.contact}, thermal "
                     f"{args.thermal})  t = {t:.1f} s", scalar_name="von Mises top (Pa)")

    def constraint_summary(d: dict[str, np.ndarray]) -> dict:
        out = {"max_hinge_residual": float(np.nanmax(np.abs(d["hinge.residual"]))),
               "max_wire_residual": float(np.nanmax(np.abs(d["wire.residual"]))),
               "max_drive_error": float(np.nanmax(np.abs(d["drive.error"]))),
               "min_x_B": float(np.nanmin(d["B.x"])), "min_x_P": float(np.nanmin(d["P.x"]))}
        for g in ("sts", "strs"):
            if f"{g}.penetration" in d:
                out[f"{g}_max_penetration"] = float(np.nanmax(d[f"{g}.penetration"]))
                out[f"{g}_max_force"] = float(np.nanmax(d[f"{g}.force"]))
        return out

    output = SceneOutput(probe_names=scene.probe_names, sample=scene.sample,
                         plates=scene.panels,
                         scalars=scalars,
                         plots=plots(scene.thermals != [] and thermal, args.drive,
                                     scene.contact is not None, args.strs == "on"),
                         switches=scene.switches, picture_times=args.pictures or (),
                         picture=picture)
    run = run_scene("deploy_array", scene.simulation, output, Path(args.out),
                    Stepping.from_args(args), scene.dofs,
                    write_every=args.write_every, progress=not args.no_progress,
                    extra=constraint_summary, args=args)
    return run.summary


def from_command_line() -> dict:
    """Parse the command line (rftc_fem.cli) and run the deployment."""
    p = cli.parser("Deployment of a folded solar array (Sec. 7.2)", "deploy_array",
                   t_end=200.0, dt=0.05)
    options.add_satellite_arguments(p)
    p.set_defaults(length=5.0, width=1.0, nx=4, ny=2, solar_angle=0.0, write_every=20,
                   pictures=[30.0, 60.0, 90.0, 120.0, 200.0], shadow="on")  # Fig. 21
    p.add_argument("--theta0", type=cli.Number(low=0.0, high=180.0, low_open=True,
                                               high_open=True),
                   default=2.0, help="stowed angle between panels (deg)")
    p.add_argument("--drive", choices=tuple(DRIVES), default="basic", help="Eq. (55) variant")
    p.add_argument("--stowed", choices=STOWED, default="zigzag",
                   help="stowed geometry: all panels zig-zagged from the satellite (s0 = 0), or "
                        "panel 1 flat on its face and panels 2-4 below (s0 = a cos(theta0/2))")
    p.add_argument("--thermal", choices=("on", "off"), default="on")
    p.add_argument("--contact", choices=("on", "off"), default="on",
                   help="STS contact between adjacent panels, STRS panels 1-2 vs the satellite")
    p.add_argument("--strs", choices=("on", "off"), default="on",
                   help="with --contact on: the panel-satellite (STRS) pairs")
    p.add_argument("--drive-times", type=cli.positive, nargs=3, default=None,
                   metavar=("T1", "T2", "T3"),
                   help="t1 t2 t3 of Eq. (55) (s, t3 - t2 = t1), instead of --drive's")
    g = p.add_argument_group("contact (Sec. 3)")
    g.add_argument("--eps-n", type=cli.positive, default=1e5, help="normal penalty (N/m^3)")
    g.add_argument("--eps-t", type=cli.positive, default=1e5, help="tangential penalty (N/m^3)")
    g.add_argument("--mu-s", type=cli.nonnegative, default=0.3, help="static friction coefficient")
    g.add_argument("--mu-d", type=cli.nonnegative, default=None,
                   help="dynamic friction coefficient (default: --mu-s)")
    g.add_argument("--contact-points", type=cli.count, default=3,
                   help="slave points per cell and direction (Gauss) of the panel-panel pairs")
    g.add_argument("--strs-points", type=cli.count, default=5,
                   help="... of the panel-satellite pairs: the contact lies near the hinge A, "
                        "which 3 miss on the default 4 x 2 cells (docs/deployment.md)")
    g.add_argument("--hinge-band", type=cli.nonnegative, default=None,
                   help="width (m) along each hinge left out of contact (default 1.5 h/sin(theta0))")

    def drive_ok(a) -> None:
        if a.drive_times is not None:
            t1, t2, t3 = a.drive_times
            if not (t1 <= t2 < t3 and np.isclose(t3 - t2, t1)):
                raise cli.UsageError(f"argument --drive-times: need t1 <= t2 < t3 and "
                                     f"t3 - t2 = t1 (Eq. 55), got {t1:g} {t2:g} {t3:g}")
        if a.mu_d is not None and a.mu_d > a.mu_s:
            raise cli.UsageError(f"argument --mu-d: {a.mu_d:g} exceeds --mu-s {a.mu_s:g}")

    args = cli.parse(p, quick=dict(t_end=1.0, dt=0.1, nx=2, ny=2, write_every=5,
                                   temperature_space="Q1"), check=drive_ok)
    s = main(args)
    if MPI.COMM_WORLD.rank == 0:
        print(f"deploy_array ({args.drive}, thermal {args.thermal}, contact {args.contact}): "
              f"{s['status']}, {s['steps']} steps, {s['wall_time_s']:.1f} s, max hinge |Phi| = "
              f"{s['max_hinge_residual']:.2e}, max |x_D - d| = {s['max_drive_error']:.2e}")
    return s


if __name__ == "__main__":
    cli.main(from_command_line)
