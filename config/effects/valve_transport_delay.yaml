# valve_transport_delay: pure delay between command and spool (shared recording b4: 3 ms).
# Generated from hydraulic_ros/diagnose/effects/valve_transport_delay.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop valve_transport_delay).
/**/plant_sim:
  ros__parameters:
    valve_delay: 0.003
