# friction_drift: friction changes over time (temperature) (generator proof: friction -0.5 % per second of run time).
# Generated from hydraulic_ros/diagnose/effects/friction_drift.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop friction_drift).
/**/plant_sim:
  ros__parameters:
    friction_drift_rate: -0.005
