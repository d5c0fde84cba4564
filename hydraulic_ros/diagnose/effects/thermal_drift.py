"""thermal_drift: the oil warms over the run, so several parameters drift together: the bulk modulus
``beta (1 + beta_rate t)``, the viscous friction ``alpha2 (1 + alpha2_rate t)`` and the internal leak
``c + leakage_rate t`` (plant extensions ``beta_drift_rate`` [1/s], ``alpha2_drift_rate`` [1/s],
``leakage_drift_rate`` [m^3/(s Pa) per s]).

Shows in both balances as errors that grow with run time: pressure transients softer and the
chambers converging late in the run, the viscous force falling while sliding. Look-alikes: friction
drift (the Coulomb and Stribeck levels over time: force only), a leak (constant over the run), entrained
air. Proven: shared recording s08 (beta -8 %, alpha2 -30 %, leak 0 -> 1e-12 over 30 s)."""
from ..fitting import Param
from .base import Effect, Variant

EFFECT = Effect(
    name="thermal_drift", kind="plant", subsystems=("hydraulic", "force"),
    variants=(Variant("", (Param("alpha2_rate", "plant:alpha2_drift_rate", "1/s", -0.05, 0.05, 1e-3,
                                 grid=(-0.01, -0.003, 0.003)),
                           Param("beta_rate", "plant:beta_drift_rate", "1/s", -0.05, 0.05, 1e-3),
                           Param("leakage_rate", "plant:leakage_drift_rate", "m^3/(s Pa s)", 0.0, 1e-12, 1e-14))),),
    signature="errors in both balances that grow with run time: softer transients, chambers converging and viscous force falling late in the run",
    separating_test="repeat one motion cold and warm, with the oil temperature measured: all three move with it",
    meaning="oil warming over the run: bulk modulus, viscous friction and leakage drift together",
    lookalikes=("friction_drift", "internal_leakage", "entrained_air"),
    example=(-0.08 / 30.0, -0.3 / 30.0, 1e-12 / 30.0),
    example_source="shared recording s08: beta -8 %, alpha2 -30 %, leak 0 -> 1e-12 m^3/(s Pa) over 30 s",
    injection=lambda value, base: {"beta_drift_rate": float(value[0]), "alpha2_drift_rate": float(value[1]),
                                   "leakage_drift_rate": float(value[2])},
    not_compensated="thermal drift over run time is not compensated")
