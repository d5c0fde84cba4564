# load_spring: external elastic load on the rod (shared recording c4: 4000 N/m relaxed at 70 mm).
# Generated from hydraulic_ros/diagnose/effects/load_spring.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop load_spring).
/**/plant_sim:
  ros__parameters:
    load_spring_stiffness: 4000.0
    load_spring_position: 0.07
