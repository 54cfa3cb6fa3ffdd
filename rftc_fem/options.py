"""Command-line options of the scenes: the material flags declared once, the paper's data
(rftc_fem/tables.py) as their defaults, and the materials they describe.

- :func:`add_material_arguments`: plate size, elastic, thermal-expansion and heat-model
  material (Eqs. 10, 40-47), with defaults from ``tables.SEC6_PLATE`` or ``tables.TABLE1``;
  the absorptivity and emissivity per face (``--absorptivity-top`` ...) or one value for
  both faces (``--absorptivity``, ``--emissivity``; Table 1).
- :func:`add_plate_arguments`: the Sec. 6 plate scenes (material, heat model, mesh).
- :func:`add_flux_arguments`, :func:`apply_flux`: the two heat loads of Sec. 6.2.
- :func:`add_satellite_arguments`: the Sec. 7 satellite and array (Table 1, model switches).
- :func:`add_membrane_argument`: the membrane rule of plates with a clamped edge (the Sec. 6
  plates, the satellite's array; not the deployment's hinged panels).
- :func:`plate_material`, :func:`thermal_material`, :func:`build_plate`: what the parsed
  flags describe.

Every value check is a ``type=`` of rftc_fem/cli.py, so a bad value is a one-line refusal.
"""
from __future__ import annotations

import argparse
from typing import Mapping

from mpi4py import MPI

from forms.heat import VARIANTS, ThermalMaterial
from forms.plate import PlateMaterial

from . import cli
from .model import COUPLINGS
from .plate import MEMBRANE_RULES, Plate, rectangle
from .shadow import MAX_CHANGE
from .tables import SEC6_PLATE, SEC62_FLUX, TABLE1
from .thermal import DEFAULT_SPACE, SPACES

FACES = ("each", "both")


def add_material_arguments(p, data: Mapping, faces: str) -> None:
    """The material flags with defaults from ``data`` (a dict of rftc_fem/tables.py);
    ``faces``: "each" declares --absorptivity-top/-bottom and --emissivity-top/-bottom,
    "both" one --absorptivity and one --emissivity for both faces."""
    if faces not in FACES:
        raise ValueError(f"faces must be one of {FACES}, got {faces!r}")
    d = data
    p.add_argument("--length", type=cli.positive, default=d["length"], help="l (m)")
    p.add_argument("--width", type=cli.positive, default=d["width"], help="b (m)")
    p.add_argument("--thickness", type=cli.positive, default=d["thickness"], help="h (m)")
    p.add_argument("--rho", type=cli.positive, default=d["rho"], help="density (kg/m^3)")
    p.add_argument("--E", type=cli.positive, default=d["E"], help="Young's modulus (Pa)")
    p.add_argument("--nu", type=cli.poisson_ratio, default=d["nu"], help="Poisson ratio")
    p.add_argument("--alpha", type=cli.finite, default=d["alpha"],
                   help="thermal expansion alpha_x = alpha_y (1/K)")
    p.add_argument("--damping", type=cli.nonnegative, default=d["damping"],
                   help="mu of C = mu M (1/s)")
    p.add_argument("--conductivity", type=cli.positive, default=d["conductivity"],
                   help="kbar (W/m/K)")
    p.add_argument("--specific-heat", type=cli.positive, default=d["specific_heat"],
                   help="c (J/kg/K)")
    if faces == "each":
        p.add_argument("--absorptivity-top", type=cli.unit_interval,
                       default=d["absorptivity_top"], help="alpha_m^+")
        p.add_argument("--absorptivity-bottom", type=cli.unit_interval,
                       default=d["absorptivity_bottom"], help="alpha_m^-")
        p.add_argument("--emissivity-top", type=cli.unit_interval, default=d["emissivity_top"],
                       help="zeta^+ (0: no emission)")
        p.add_argument("--emissivity-bottom", type=cli.unit_interval,
                       default=d["emissivity_bottom"], help="zeta^-")
    else:
        p.add_argument("--absorptivity", type=cli.unit_interval, default=d["absorptivity"],
                       help="alpha_m of both faces")
        p.add_argument("--emissivity", type=cli.unit_interval, default=d["emissivity"],
                       help="zeta of both faces")
    p.add_argument("--reference-temperature", type=cli.nonnegative, default=d["T_ref"],
                   help="T_r (K), stress-free absolute temperature")


def add_plate_arguments(p: argparse.ArgumentParser, nx: int, ny: int) -> None:
    """Material, geometry, heat-model and mesh flags of the Sec. 6 plate scenes."""
    g = p.add_argument_group("plate and material (paper Sec. 6.1)")
    add_material_arguments(g, SEC6_PLATE, faces="each")
    g.add_argument("--ambient-temperature", type=cli.nonnegative, default=0.0, help="T_a (K)")
    g.add_argument("--q-bottom", type=cli.finite, default=0.0,
                   help="prescribed absorbed flux on the lower face (W/m^2)")
    g = p.add_argument_group("discretisation")
    g.add_argument("--nx", type=cli.count, default=nx, help="elements along the length")
    g.add_argument("--ny", type=cli.count, default=ny, help="elements across the width")
    g.add_argument("--model", choices=("linear", "nonlinear"), default="nonlinear",
                   help="plate model (small-deformation or ANCF Kirchhoff)")
    add_membrane_argument(g)
    add_integration_arguments(g)


def add_membrane_argument(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """--membrane: the plate's rule for its normal membrane strains (``Plate(membrane=)``), in
    the scenes whose plates have a clamped edge (the Sec. 6 plates, the satellite's array)."""
    p.add_argument("--membrane", choices=MEMBRANE_RULES, default="full",
                   help="integration of the normal membrane strains: full (4x4 points) or "
                        "reduced (2x2: no membrane locking on coarse meshes; for plates with a "
                        "clamped edge, docs/model.md 'Quadrature')")


def add_integration_arguments(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """The time integrators and the heat model's discretisation, in every scene:
    generalized-alpha rho_inf (Eqs. 56-59), the theta-method's theta, the T1 equation
    (Eq. 47 Galerkin-weighted or literally) and the space of [T0, T1]."""
    p.add_argument("--rho-inf", type=cli.unit_interval, default=0.6,
                   help="generalized-alpha rho_inf")
    p.add_argument("--theta", type=cli.unit_interval, default=0.5, help="theta-method theta")
    p.add_argument("--heat-variant", choices=VARIANTS, default="galerkin",
                   help="T1 equation: galerkin (z-weighted) or literal (Eq. 47, b1 = 0)")
    p.add_argument("--temperature-space", choices=SPACES, default=DEFAULT_SPACE,
                   help="space of [T0, T1]")
    p.add_argument("--coupling", choices=COUPLINGS, default="monolithic",
                   help="monolithic: one Newton solve of every unknown per step (Eq. 69); "
                        "staggered: the temperatures first with the last step's configuration, "
                        "then the mechanics")


def add_flux_arguments(p: argparse.ArgumentParser) -> None:
    """The heat load of the Sec. 6.2 cantilever: --flux constant|coupled sets --q-t,
    --incidence and --thermal-model (tables.SEC62_FLUX) unless given (:func:`apply_flux`)."""
    g = p.add_argument_group("heat load (paper Sec. 6.2)")
    g.add_argument("--flux", choices=sorted(SEC62_FLUX), default="coupled",
                   help="constant: RFCT, q_T = 1067, alpha_0 = 0; coupled: RFTC, q_T = 2525, "
                        "alpha_0 = 65 deg")
    g.add_argument("--q-t", type=cli.nonnegative, help="q_T (W/m^2); default from --flux")
    g.add_argument("--incidence", type=cli.finite, help="alpha_0 (degrees); default from --flux")
    g.add_argument("--thermal-model", choices=("rfct", "rftc", "rfc"),
                   help="default from --flux")
    add_sun_azimuth_argument(g, "0 feeds the vibration, 180 damps it")


def add_sun_azimuth_argument(p: argparse.ArgumentParser | argparse._ArgumentGroup,
                             meaning: str) -> None:
    """--sun-azimuth (Sun.azimuth in degrees); ``meaning``: what 0 means in the scene."""
    p.add_argument("--sun-azimuth", type=cli.finite, default=0.0,
                   help=f"direction of the rays' in-plane component (degrees from +x; {meaning})")


def apply_flux(args: argparse.Namespace) -> None:
    """Set the values of --flux that were not given (after parsing)."""
    for key, value in SEC62_FLUX[args.flux].items():
        if getattr(args, key) is None:
            setattr(args, key, value)


def add_satellite_arguments(p: argparse.ArgumentParser) -> None:
    """Table 1 data and the model switches of the Sec. 7 scenes (satellite, maneuver,
    deployment)."""
    d = TABLE1
    p.add_argument("--model", choices=("rftc", "rfct", "rfc"), default="rftc",
                   help="RFTC: incidence from the deformed normal; RFCT: constant; RFC: no heat")
    p.add_argument("--solar-angle", type=cli.finite, default=d["solar_angle_deg"], help="a0 (deg)")
    p.add_argument("--solar-flux", type=cli.nonnegative, default=d["S0"], help="S0 (W/m^2)")
    add_material_arguments(p, d, faces="both")
    p.add_argument("--nx", type=cli.count, default=16, help="elements along the length")
    p.add_argument("--ny", type=cli.count, default=2, help="elements across the width")
    add_integration_arguments(p)
    p.add_argument("--write-every", type=cli.count, default=10, help="XDMF every N steps")
    p.add_argument("--pictures", type=cli.nonnegative, nargs="*", default=None,
                   help="times (s) of PNG pictures of the deformed system (no value: none)")
    add_sun_azimuth_argument(p, "0: the sun stands over the hub side")
    p.add_argument("--sun-rise", type=cli.nonnegative, default=0.0, metavar="SECONDS",
                   help="the solar flux rises linearly from 0 over this time instead of "
                        "switching on at t = 0 (0: the paper's sudden start)")
    p.add_argument("--shadow", choices=("on", "off"), default="off",
                   help="shadows of the other bodies on the plates (c_s, Eq. 36); the hub's covers "
                        "the array's root x < 1 + tan(a0) m when the sun stands over the hub side")
    p.add_argument("--shadow-change", type=cli.Number(low=0.0, high=1.0, low_open=True),
                   default=MAX_CHANGE, metavar="C",
                   help="adaptive step (--tol): the largest change of c_s at a node in one "
                        "step, at the rate of the last step (a shadow's edge sweeping a cell)")
    p.add_argument("--hub-mass", type=cli.positive, default=d["hub_mass"], help="hub mass (kg)")
    p.add_argument("--hub-inertia", type=cli.positive, nargs=3, default=list(d["hub_inertia"]),
                   metavar=("JX", "JY", "JZ"), help="hub inertia in its frame (kg m^2)")


def plate_material(args: argparse.Namespace) -> PlateMaterial:
    """The PlateMaterial of the parsed material flags (Eq. 10)."""
    return PlateMaterial(E=args.E, nu=args.nu, rho=args.rho, thickness=args.thickness,
                         alpha_x=args.alpha, alpha_y=args.alpha, damping=args.damping)


def _face(args: argparse.Namespace, name: str, side: str) -> float:
    """``--NAME-SIDE`` if declared per face, else ``--NAME`` (both faces)."""
    per_face = f"{name}_{side}"
    return getattr(args, per_face) if hasattr(args, per_face) else getattr(args, name)


def thermal_material(args: argparse.Namespace) -> ThermalMaterial:
    """The ThermalMaterial of the parsed material flags (Eqs. 40-47)."""
    return ThermalMaterial(args.conductivity, args.specific_heat,
                           absorptivity_top=_face(args, "absorptivity", "top"),
                           absorptivity_bottom=_face(args, "absorptivity", "bottom"),
                           emissivity_top=_face(args, "emissivity", "top"),
                           emissivity_bottom=_face(args, "emissivity", "bottom"),
                           reference_temperature=args.reference_temperature)


def build_plate(comm: MPI.Comm, args: argparse.Namespace, name: str = "plate") -> Plate:
    """The l x b plate of the parsed flags (nx x ny cells, --model linear or nonlinear,
    --membrane full or reduced)."""
    return Plate(rectangle(comm, args.length, args.width, args.nx, args.ny),
                 plate_material(args), name=name, linear=args.model == "linear",
                 membrane=args.membrane)
