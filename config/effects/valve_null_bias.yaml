# valve_null_bias: spool null offset (shared recording c1: null at +0.12 V).
# Generated from hydraulic_ros/diagnose/effects/valve_null_bias.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop valve_null_bias).
/**/plant_sim:
  ros__parameters:
    valve_null_bias: 0.12
