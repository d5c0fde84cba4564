# position_dependent_friction: friction varies along the stroke (shared recording c3: a bump at 90 mm).
# Generated from hydraulic_ros/diagnose/effects/position_dependent_friction.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop position_dependent_friction).
/**/plant_sim:
  ros__parameters:
    friction_bump_height: 0.8
    friction_bump_position: 0.09
    friction_bump_width: 0.012
