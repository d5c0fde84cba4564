# supply_pressure_drop: supply pressure falls by droop * flow drawn (generator proof: 1.5e10 Pa s/m^3).
# Generated from hydraulic_ros/diagnose/effects/supply_pressure_drop.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop supply_pressure_drop).
/**/plant_sim:
  ros__parameters:
    supply_droop: 15000000000.0
