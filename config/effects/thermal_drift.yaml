# thermal_drift: oil warming over the run: bulk modulus, viscous friction and leakage drift together (shared recording s08: beta -8 %, alpha2 -30 %, leak 0 -> 1e-12 m^3/(s Pa) over 30 s).
# Generated from hydraulic_ros/diagnose/effects/thermal_drift.py (python -m hydraulic_ros.diagnose.effects --write-config config/effects); do not edit by hand.
# The true plant (or sensor chain) of plant_sim only: the key /**/plant_sim reaches no other node,
# so the effect is hidden from the controller's model (hydraulic-demo --close-the-loop thermal_drift).
/**/plant_sim:
  ros__parameters:
    beta_drift_rate: -0.0026666666666666666
    alpha2_drift_rate: -0.01
    leakage_drift_rate: 3.3333333333333334e-14
