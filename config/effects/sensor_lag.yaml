# sensor_lag: lag in the position signal (shared recording b2: first-order LVDT lag 4 ms).
# Generated from hydraulic_ros/diagnose/effects/sensor_lag.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop sensor_lag).
/**/plant_sim:
  ros__parameters:
    position_sensor_lag: 0.004
    position_sensor_lag_order: 1
