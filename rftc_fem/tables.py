"""The paper's data, in SI units: one place for every scene, script and test.

- ``TABLE1``: Table 1, the Sec. 7.1 satellite and its array (also the material of the Sec. 7.2
  panels). The initial angle of incidence is lost from the paper's text; the scenes take
  a0 = 65 deg, the angle of Sec. 6.2.
- ``SEC6_PLATE``: the plate of Secs. 6.1 and 6.2 (l x b x h, material; no damping, the
  upper face absorbs, no emission, T_r = 0).
- ``SEC62_FLUX``: the two heat loads of Sec. 6.2 (constant incidence, RFCT; coupled, RFTC):
  absorbed flux q_T (W/m^2) and incidence alpha_0 (deg).
- ``SEC72``: the deployment of Sec. 7.2 (one side of the array, the contact law, Eq. 55).
"""
from __future__ import annotations

TABLE1 = {"hub_size": 2.0, "hub_mass": 2000.0, "hub_inertia": (200.0, 200.0, 200.0),
          "length": 8.0, "width": 1.0, "thickness": 0.01, "E": 1.93e9, "nu": 0.3,
          "rho": 36.8, "damping": 1e-4, "alpha": 2.3e-5, "specific_heat": 921.0,
          "conductivity": 1.5, "S0": 1350.0, "absorptivity": 0.79, "heat_source": 0.0,
          "emissivity": 0.7, "gravity": 0.0, "T_ref": 273.0, "solar_angle_deg": 65.0}

SEC6_PLATE = {"length": 4.0, "width": 2.0, "thickness": 0.01, "rho": 36.8, "E": 1.93e9,
              "nu": 0.3, "alpha": 2.3e-5, "conductivity": 1.5, "specific_heat": 921.0,
              "damping": 0.0, "absorptivity_top": 1.0, "absorptivity_bottom": 0.0,
              "emissivity_top": 0.0, "emissivity_bottom": 0.0, "T_ref": 0.0}

SEC62_FLUX = {"constant": {"thermal_model": "rfct", "q_t": 1067.0, "incidence": 0.0},
              "coupled": {"thermal_model": "rftc", "q_t": 2525.0, "incidence": 65.0}}

SEC72 = {"length": 5.0, "width": 1.0, "panels": 4, "theta0_deg": 2.0, "solar_angle_deg": 0.0,
         "eps_n": 1e5, "eps_t": 1e5, "mu_s": 0.3, "mu_d": 0.3,
         "drive_times": (12.0, 108.0, 120.0), "t_e": 200.0}
