# pressure_sensor_offset: measured minus true pressure (shared recording b3: p1 sensor -15 kPa).
# Generated from hydraulic_ros/diagnose/effects/pressure_sensor_offset.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop pressure_sensor_offset).
/**/plant_sim:
  ros__parameters:
    pressure_sensor_offset_p1: -15000.0
