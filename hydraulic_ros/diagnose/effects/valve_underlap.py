"""valve_underlap: every control edge of the spool is open by ``width`` [V] at null, so both edges
pass flow near 0 V (plant extension ``underlap_width``; the opposite of a deadband).

Shows in the hydraulic balance: the flow gain is steeper within +-width of null (two edges meter
at once), and with the spool at null the chambers drift towards a common pressure between supply
and tank. Look-alikes: internal leakage (a drift towards equal pressures, but across the piston), a
null bias (flow at null of one sign), a supply drop. Proven: shared recording s06 (0.35 V)."""
from .base import Effect, single

EFFECT = Effect(
    name="valve_underlap", kind="valve", subsystems=("hydraulic",),
    variants=single("width", "plant:underlap_width", "V", 0.0, 2.0, 0.02, (0.05, 0.15, 0.4, 0.8)),
    signature=("flow gain steeper within +-width of null; at null both chambers connected to supply and tank, "
               "drifting to a common pressure"),
    separating_test=("piston blocked, spool at null: an underlap holds both chambers at a pressure between supply "
                     "and tank and passes a null flow; a leak across the piston drives them together whatever the spool"),
    meaning="underlapped spool: flow at null",
    lookalikes=("internal_leakage", "valve_null_bias", "supply_pressure_drop"),
    example=0.35, example_source="shared recording s06: 0.35 V on all edges",
    compensation="the underlap in the law's valve flow model (b)", compensating_parameters=("underlap_width",))
