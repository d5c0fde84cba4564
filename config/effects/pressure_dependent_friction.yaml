# pressure_dependent_friction: seal friction grows with the chamber pressures (shared recording s04: 5e-5 N/Pa).
# Generated from hydraulic_ros/diagnose/effects/pressure_dependent_friction.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop pressure_dependent_friction).
/**/plant_sim:
  ros__parameters:
    friction_pressure_coefficient: 5.0e-05
    alpha0: 32.11865918618849
