# hardware_bridge parameters (ROS 2 parameter-file layout):
#   hardware_bridge --ros-args --params-file config/hardware_bridge.yaml
#   ros2 param load /hydraulic/hardware_bridge config/hardware_bridge.yaml
# One file per node, "/**" section (see config/smc_controller.yaml). The DAQ-unit keys are read at
# configure: change them while the bridge is unconfigured (an unchanged value is accepted in any state).
# SI units; see docs/udp_protocol.md for the device side. The defaults in the code are these values.
/**:
  ros__parameters:
    # --- DAQ unit (UDP, docs/udp_protocol.md) ---
    device_host: "127.0.0.1"     # DAQ unit / device_emulator address
    device_port: 49152           # its UDP port (commands, status)
    local_host: "127.0.0.1"      # local address for sensor datagrams
    local_port: 49153            # local UDP port for sensor datagrams
    keepalive_period: 0.02       # s, the current output is re-sent at least this often
    # --- authentication (drivers/auth.py, docs/udp_protocol.md): read at configure ---
    auth_key_file: ""            # shared DAQ key (hex, mode 0600); "": $HYDRAULIC_ROS_DAQ_KEY or ~/.config/hydraulic_ros/daq.key
    allow_unauthenticated: false # true: protocol version 1 without a MAC (an isolated link only; warns at start)
    # --- safety (drivers/safety.py) ---
    watchdog_timeout: 0.05       # s, 0 V when no /hydraulic/valve_command within this time
    sensor_timeout: 0.1          # s, 0 V when no sensor sample within this time
    soft_limit_min: 0.002        # m, 2 mm above the bottom end: retracting commands zeroed below
    soft_limit_max: 0.1504       # m, 2 mm below the top of the 0.1524 m stroke: extending commands zeroed above
    ramp_in_time: 0.0            # s, after activate the command limit ramps 0 -> 10 V over this time (0: at once)
    reset_reactivates: false     # an e-stop reset re-activates (needs ramp_in_time > 0); false: activate by hand
    # --- calibration (thesis chapter II) ---
    piston_lvdt_gain: 0.010885714285714286   # m/V, DTR-451: -7..+7 V over 0.1524 m (0.1524/14)
    piston_lvdt_offset: 0.0762               # m at 0 V (x_p = (V + 7)*0.1524/14)
    spool_lvdt_gain: 1.0                     # V/V, spool position kept in volts as in the thesis
    spool_lvdt_offset: 0.0                   # V
    shunt_resistance: 250.0                  # Ohm, 4-20 mA -> 1-5 V
    pressure_full_scale: 2068427.1           # Pa at 20 mA: 300 psi, Omega PX215-300GI (table 2.4); 0 Pa at 4 mA
    publish_supply: true                     # publish /hydraulic/supply/pressure (channel 4)
