# valve_asymmetry: flow gain for x_v < 0 over that for x_v > 0 (shared recording b6: negative openings pass 0.8 of the flow).
# Generated from hydraulic_ros/diagnose/effects/valve_asymmetry.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop valve_asymmetry).
/**/plant_sim:
  ros__parameters:
    asymmetry_ratio: 0.8
