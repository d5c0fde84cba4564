# plant_sim parameters (ROS 2 parameter-file layout). The simulated (true) plant is config/hydraulic_ros.yaml
# plus whatever this section overrides: put true-plant values that differ from the controller's model here.
#   plant_sim --ros-args --params-file config/hydraulic_ros.yaml --params-file config/plant_sim.yaml
#   ros2 param load /hydraulic/plant_sim config/plant_sim.yaml
# One file per node, "/**" section (see config/smc_controller.yaml); writable parameters only (clock_mode,
# sample_rate, initial_position, publish_supply are read-only: give them with -p at start). run_until is
# run control, not configuration, and stays out. The defaults in the code are these values.
/**:
  ros__parameters:
    n_sub: 2                       # integrator substeps per sample
    sensor_noise: false            # white sensor noise at the typical levels of docs/design/plant_model.md
    noise_seed: -1                 # -1: random
    watchdog_timeout: 0.05         # s, realtime: 0 V when no valve command within this time
    supply_rate: 10.0              # Hz, rate of supply/pressure
    clock_period: 0.01             # s, lockstep: /clock every this much simulated time
    lockstep_resend_timeout: 0.5   # s, lockstep: re-publish an unanswered sample after this wall time
    lockstep_max_speed: 0.0        # lockstep: at most this many simulated s per wall s (0: as fast as it goes)
    lockstep_wait_for_estimate: true  # lockstep: wait for friction_estimator's estimate of each sample
