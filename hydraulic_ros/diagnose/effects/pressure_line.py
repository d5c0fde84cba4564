"""pressure_line: the pressure sensors sit at the valve ports, each chamber behind a hose with flow
resistance ``resistance`` [Pa s/m^3] and oil volume ``volume`` [m^3] (plant extensions
``line_resistance``, ``line_volume``).

Shows in both balances while oil flows: the measured (port) pressure leads the chamber's by
``R q`` (the supplied chamber reads high, the draining one low), so the hydraulic balance sees the
orifice at a pressure the chamber does not have, and the force balance a driving force that is off by
``A1 R q1 + A2 R q2`` during every move and nothing at rest. Both the resistance and the hose's oil
volume (a lag ``R V / beta`` of a few ms at these sizes: the hydraulic balance replays the port
pressures as states of their own) are fitted; the resistance is the main parameter. Look-alikes: a valve
deadband or null bias (a flow-dependent pressure error near null), a pressure-sensor gain (an error
growing with the pressure, not the flow). A resistance below
:data:`~hydraulic_ros.diagnose.balances.LINE_NEGLIGIBLE` (1e6 Pa s/m^3, a 100 Pa drop at full flow)
is replayed as no hose. The evidence must
be in the chambers' pressures (``evidence_channels``): a hose that shifts the force balance by
``R q A`` shifts the port pressures by ``R q``, several noise levels at these sizes; a gain in the
force balance alone is a flow-like term standing in for viscous friction and a pressure lag (clean
shared recordings a4 and s01: force-balance gains of about 900 and 700 at R 1.4e8 and 2.6e8, the
chambers' balance no better). Proven: shared recording s03 (1.5e9 Pa s/m^3)."""
from ..fitting import Param
from .base import Effect, Variant

EFFECT = Effect(
    name="pressure_line", kind="plant", subsystems=("hydraulic", "force"),
    variants=(Variant("", (Param("resistance", "plant:line_resistance", "Pa s/m^3", 0.0, 1e11, 1e8,
                                 grid=(3e8, 1e9, 3e9, 1e10)),
                           Param("volume", "plant:line_volume", "m^3", 1e-8, 1e-4, 1e-6, log=True))),),
    signature=("measured pressures lead the chambers' by R q while oil flows (supplied chamber high, draining one "
               "low); the force balance is off during moves, not at rest"),
    separating_test=("hold the piston against a stop with the spool open a little: a line shows a steady port-to-"
                     "chamber drop R q (compare a sensor on the cylinder itself), a sensor gain does not change with the flow"),
    meaning="hoses between the valve and the chambers, pressure sensors at the ports",
    lookalikes=("valve_deadband", "valve_null_bias", "pressure_sensor_gain"),
    example=(1.5e9, 6e-6), example_source="shared recording s03: 1.5e9 Pa s/m^3, 6e-6 m^3 per hose",
    injection=lambda value, base: {"line_resistance": float(value[0]), "line_volume": float(value[1])},
    compensation="chamber pressures estimated from the measured port pressures and the valve flow (p - R q)",
    compensating_parameters=("line_resistance",),
    evidence_channels=("p1", "p2"))
