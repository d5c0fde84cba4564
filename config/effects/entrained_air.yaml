# entrained_air: effective bulk modulus falls at low pressure (generator proof: air fraction 0.1).
# Generated from hydraulic_ros/diagnose/effects/entrained_air.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop entrained_air).
/**/plant_sim:
  ros__parameters:
    air_fraction: 0.1
