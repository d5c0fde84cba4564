"""internal_leakage: leak across the piston from chamber 1 to chamber 2, laminar ``q = c (p1 - p2)``
(plant extension ``leakage_coefficient``) or turbulent ``q = c_t sqrt(p1 - p2)``
(``leakage_turbulent_coefficient``); the better form on held-out data is reported.

Shows in the hydraulic balance: with the spool near its null the chamber pressures drift towards
each other while the model holds them. Look-alikes: a valve null bias or deadband (the spool off
zero while nothing flows), a payload (the controller holds the spool off zero under load).
Proven: shared recordings a3 (laminar 1.5e-12 behind a model that is off: 1.517e-12), c6 (turbulent),
generator (laminar 3e-12, turbulent 1e-9)."""
from ..fitting import Param
from .base import Effect, Variant


def _inject(value, base):
    """``c`` (laminar, m^3/(s Pa)) or ``("laminar" | "turbulent", c)``."""
    form, c = value if isinstance(value, tuple) else ("laminar", value)
    return {"leakage_coefficient" if form == "laminar" else "leakage_turbulent_coefficient": float(c)}


EFFECT = Effect(
    name="internal_leakage", kind="plant", subsystems=("hydraulic",),
    variants=(
        Variant("laminar", (Param("coefficient", "plant:leakage_coefficient", "m^3/(s Pa)", 0.0, 1e-9, 1e-12,
                                  grid=(3e-13, 1e-12, 3e-12, 1e-11, 3e-11)),), report=(("form", "laminar"),)),
        Variant("turbulent", (Param("coefficient", "plant:leakage_turbulent_coefficient", "m^3/(s sqrt(Pa))", 0.0,
                                    1e-6, 1e-10, grid=(1e-11, 3e-11, 1e-10, 3e-10, 1e-9)),),
                report=(("form", "turbulent"),)),
    ),
    signature="chamber pressures converge (p1 - p2 shrinks) and the piston creeps while the spool is closed",
    separating_test=("hold the spool closed with the piston blocked: p1 - p2 decays (exponentially for a laminar "
                     "leak, faster at large p1 - p2 for a turbulent one)"),
    meaning="leak across the piston", lookalikes=("valve_null_bias", "valve_deadband", "payload_mass"),
    example=1.5e-12, example_source="shared recording a3: laminar 1.5e-12 m^3/(s Pa)", injection=_inject,
    compensation="the leak flow's pressure-rate term in f_hat",
    compensating_parameters=("leakage_coefficient", "leakage_turbulent_coefficient"))
