# payload_mass: unmodelled moving mass (shared recording b7: 3 kg on the rod).
# Generated from hydraulic_ros/diagnose/effects/payload_mass.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop payload_mass).
/**/plant_sim:
  ros__parameters:
    mass: 3.5
