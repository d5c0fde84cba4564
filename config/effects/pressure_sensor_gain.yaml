# pressure_sensor_gain: measured over true pressure (shared recording c5: p1 sensor gain 0.96).
# Generated from hydraulic_ros/diagnose/effects/pressure_sensor_gain.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop pressure_sensor_gain).
/**/plant_sim:
  ros__parameters:
    pressure_sensor_gain_p1: 0.96
