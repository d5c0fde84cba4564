# load_compliance: load on a compliant coupling: a lightly damped resonance (shared recording s05: 0.35 kg at 30 Hz, damping ratio 0.004).
# Generated from hydraulic_ros/diagnose/effects/load_compliance.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop load_compliance).
/**/plant_sim:
  ros__parameters:
    load_mass: 0.35
    load_frequency: 30.0
    load_damping_ratio: 0.004
