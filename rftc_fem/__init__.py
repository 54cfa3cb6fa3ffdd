"""rftc-fem: rigid-flexible-thermal coupling dynamics of hub and multiplate systems (DOLFINx)."""
from .assembly import MonolithicSystem
from .contact import Contact, ContactPair, RigidSurface
from .deployment import ArrayGeometry, deployment
from .elements import MeshNotSupportedError, cell_frame, hermite_interpolate, position_space
from .hinges import FixedPoint, GuideWire, Hinge, PrescribedDisplacement, body_hinge
from .integrators import AlphaParameters, GeneralizedAlpha, ThetaMethod
from .model import BodyDynamics, Model, PlateDynamics
from .newton import NewtonSolver
from .nodal_energy import EdgeMoment, TorsionalSpring
from .plate import Plate, rectangle
from .probes import PlateProbes
from .shadow import ShadowCaster
from .simulation import Simulation, solve_static
from .thermal import Sun, ThermalPlate, temperature_space
from .thermal_scene import thermal_simulation

__all__ = ["AlphaParameters", "ArrayGeometry", "BodyDynamics", "Model", "PlateDynamics", "Contact", "ContactPair", "EdgeMoment",
           "FixedPoint", "GeneralizedAlpha", "GuideWire", "Hinge", "PrescribedDisplacement", "ShadowCaster",
           "TorsionalSpring", "body_hinge", "deployment",
           "MeshNotSupportedError", "MonolithicSystem", "NewtonSolver", "Plate", "PlateProbes",
           "RigidSurface", "Simulation", "ThetaMethod", "cell_frame",
           "hermite_interpolate", "position_space", "rectangle", "solve_static",
           "Sun", "ThermalPlate", "temperature_space", "thermal_simulation"]
