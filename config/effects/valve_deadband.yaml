# valve_deadband: spool overlap (shared recording b1: overlap 0.25 V either side).
# Generated from hydraulic_ros/diagnose/effects/valve_deadband.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop valve_deadband).
/**/plant_sim:
  ros__parameters:
    deadband_width: 0.25
