"""Geometry: panel meshes the ANCF plate element can carry, and the paper's scenes placed in
the global frame (pure numpy + meshio; no DOLFINx).

``python -m meshes satellite|deployment FILE`` writes a scene's geometry for ParaView;
``meshes.read(path)`` checks a user's own panel mesh.
"""
from .panel import PanelMesh, PanelMeshError, check, read, rectangle
from .scenes import STOWED, FoldedArray, Part, deployment, satellite, write

__all__ = ["STOWED", "FoldedArray", "PanelMesh", "PanelMeshError", "Part", "check",
           "deployment", "read", "rectangle", "satellite", "write"]
