# valve_underlap: underlapped spool: flow at null (shared recording s06: 0.35 V on all edges).
# Generated from hydraulic_ros/diagnose/effects/valve_underlap.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop valve_underlap).
/**/plant_sim:
  ros__parameters:
    underlap_width: 0.35
