# position_sensor_nonlinearity: quadratic position-sensor nonlinearity (shared recording s07: -0.6 1/m about 0.07 m).
# Generated from hydraulic_ros/diagnose/effects/position_sensor_nonlinearity.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop position_sensor_nonlinearity).
/**/plant_sim:
  ros__parameters:
    position_sensor_quadratic: -0.6
    position_sensor_centre: 0.07
