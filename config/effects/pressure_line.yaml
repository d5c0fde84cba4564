# pressure_line: hoses between the valve and the chambers, pressure sensors at the ports (shared recording s03: 1.5e9 Pa s/m^3, 6e-6 m^3 per hose).
# Generated from hydraulic_ros/diagnose/effects/pressure_line.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop pressure_line).
/**/plant_sim:
  ros__parameters:
    line_resistance: 1500000000.0
    line_volume: 6.0e-06
