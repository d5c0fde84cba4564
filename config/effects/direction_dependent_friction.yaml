# direction_dependent_friction: friction moving down over friction moving up (shared recording c2: friction moving down 1.4 times up).
# Generated from hydraulic_ros/diagnose/effects/direction_dependent_friction.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop direction_dependent_friction).
/**/plant_sim:
  ros__parameters:
    friction_direction_ratio: 1.4
