# internal_leakage: leak across the piston (shared recording a3: laminar 1.5e-12 m^3/(s Pa)).
# Generated from hydraulic_ros/diagnose/effects/internal_leakage.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop internal_leakage).
/**/plant_sim:
  ros__parameters:
    leakage_coefficient: 1.5e-12
