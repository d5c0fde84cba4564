# Controller and estimator defaults of hydraulic_ros (ROS 2 parameter-file layout):
#   smc_controller --ros-args --params-file config/smc_controller.yaml
# The smc_controller node reads the gains, control_rate, trigger and stale_timeout_periods;
# the friction_estimator node reads velocity_estimator, observer_bandwidth and
# velocity_filter_time_constant. Gains are the chapter 6 law (thesis eq. 6.20-6.31).
/**:
  ros__parameters:
    lambda1: 8.0                        # 1/s, sliding surface s = e'' + lambda1 e' + lambda2 e (thesis 8)
    lambda2: 32.0                       # 1/s^2 (thesis 32)
    eta: 1.0e4                          # m/s^3, reaching gain (thesis 1e4 step / 5e4 sine at an unknown rate)
    eps: 1.0                            # m/s^2, boundary-layer thickness of sat(s/eps) (thesis 0.1)
    switching_law: "sat"                # sat (boundary layer) or sgn (pure switching)
    uncertainty_bound: 0.0              # m/s^3, F of eq. 6.31, K = F + eta
    control_rate: 1000.0                # Hz, control rate (= sensor sample rate of plant_sim / the bridge)
    velocity_estimator: "observer"      # observer or filtered_derivative (thesis 1/(0.4 s + 1))
    observer_bandwidth: 100.0           # rad/s, triple pole of the kinematic (x, v, a) observer
    velocity_filter_time_constant: 0.4  # s, thesis' velocity filter (filtered_derivative only)
    stale_timeout_periods: 10           # control periods without a sensor sample before 0 V
