"""run_scene returns the run as data: its probe history is probes.csv as written, its summary
is summary.json as written, and the scene's extra entries (computed from the history) are in
that one file."""
from __future__ import annotations

import json

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from forms.plate import PlateMaterial
from rftc_fem import io
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.plate import Plate, rectangle
from rftc_fem.probes import PlateProbes
from rftc_fem.runner import SceneOutput, Stepping, run_scene
from rftc_fem.simulation import Simulation


def test_returned_run_is_what_the_files_hold(tmp_path):
    plate = Plate(rectangle(MPI.COMM_WORLD, 1.0, 0.1, 4, 1),
                  PlateMaterial(E=1e9, nu=0.0, rho=100.0, thickness=0.01))
    bcs = [plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))]
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(0.8))
    q = fem.Constant(plate.mesh, 10.0)
    F = plate.dynamic_residual(alpha.acceleration, alpha.velocity) \
        - q * ufl.TestFunction(plate.V)[2] * plate.dx
    system = MonolithicSystem([plate.r], [F], bcs)
    probes = PlateProbes(plate.mesh, {"P": (1.0, 0.05)}, {"w": plate.r[2] - plate.R[2]})
    calls = []

    def extra(history: dict[str, np.ndarray]) -> dict:
        calls.append(sorted(history))
        return {"max_abs_w": float(np.abs(history["P.w"]).max())}

    run = run_scene("test/runner", Simulation(system, [alpha]),
                    SceneOutput(probes.names, probes.sample), tmp_path,
                    Stepping(0.03, 0.01), system.size, progress=False, extra=extra)
    d = np.genfromtxt(tmp_path / "probes.csv", delimiter=",", names=True, deletechars="",
                      ndmin=1)
    assert list(run.history) == list(d.dtype.names) == ["t", "P.w"]
    for name in d.dtype.names:
        assert np.array_equal(run.history[name], d[name])          # bit for bit
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written == json.loads(json.dumps(io.json_safe(run.summary)))
    assert run.status == written["status"] == "completed"
    assert written["steps"] == len(d) - 1 == 3
    assert written["max_abs_w"] == np.abs(d["P.w"]).max() > 0.0
    assert calls == [["P.w", "t"]]                                  # once, at the end
