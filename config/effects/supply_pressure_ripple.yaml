# supply_pressure_ripple: periodic supply pressure (shared recording s12: 120 kPa at 6 Hz).
# Generated from hydraulic_ros/diagnose/effects/supply_pressure_ripple.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop supply_pressure_ripple).
/**/plant_sim:
  ros__parameters:
    supply_ripple_amplitude: 120000.0
    supply_ripple_frequency: 6.0
