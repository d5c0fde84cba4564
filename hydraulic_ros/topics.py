"""Topic names, message types, units and QoS of the node graph (no rclpy here).

One sensor sample is three messages with the same header stamp: the joint
state (piston position and spool position) and one FluidPressure per chamber.

| topic | type | content | QoS |
|---|---|---|---|
| ``/hydraulic/joint_states`` | sensor_msgs/JointState | name ``[piston, spool]``, position ``[x_p (m), x_v (V, valve LVDT as in the thesis)]`` | sensor data |
| ``/hydraulic/chamber_1/pressure`` | sensor_msgs/FluidPressure | p1, Pa gauge (cap side) | sensor data |
| ``/hydraulic/chamber_2/pressure`` | sensor_msgs/FluidPressure | p2, Pa gauge (rod side) | sensor data |
| ``/hydraulic/supply/pressure`` | sensor_msgs/FluidPressure | supply pressure, Pa gauge, where measured | sensor data |
| ``/hydraulic/valve_command`` | std_msgs/Float64 | valve command u, V | reliable, depth 10 |
| ``/hydraulic/setpoint`` | std_msgs/Float64 | piston setpoint x_ref, m (absolute) | reliable, transient local, depth 1 |
| ``/hydraulic/setpoint_trajectory`` | std_msgs/Float64MultiArray | optional x_d and its three derivatives (m, m/s, m/s^2, m/s^3), stamp in ``layout.dim[0].label`` (``setpoint sine`` publishes it, `--lead` ahead of the stamp) | reliable, depth 10 |
| ``/hydraulic/friction_estimate`` | sensor_msgs/JointState | name ``[piston, bristle]``: position ``[x_hat m, z m]``, velocity ``[v_hat m/s, z' m/s]``, effort ``[F_f N, 0]`` | sensor data |
| ``/hydraulic/controller_diagnostics`` | std_msgs/Float64MultiArray | ``DIAGNOSTICS_FIELDS`` in order | sensor data |
| ``/clock`` | rosgraph_msgs/Clock | simulated time (plant_sim in lockstep) | clock QoS |
"""

NAMESPACE = "/hydraulic"
JOINT_STATES = "/hydraulic/joint_states"
CHAMBER_1_PRESSURE = "/hydraulic/chamber_1/pressure"
CHAMBER_2_PRESSURE = "/hydraulic/chamber_2/pressure"
SUPPLY_PRESSURE = "/hydraulic/supply/pressure"
VALVE_COMMAND = "/hydraulic/valve_command"
SETPOINT = "/hydraulic/setpoint"
SETPOINT_TRAJECTORY = "/hydraulic/setpoint_trajectory"  # std_msgs/Float64MultiArray, optional
FRICTION_ESTIMATE = "/hydraulic/friction_estimate"
CONTROLLER_DIAGNOSTICS = "/hydraulic/controller_diagnostics"
ESTOP = "/hydraulic/estop"  # std_msgs/Bool: true latches the e-stop (bridge, plant_sim)
ESTOP_RESET = "/hydraulic/estop_reset"  # std_msgs/Bool: true resets a latched e-stop
CLOCK = "/clock"

PISTON_JOINT = "piston"
SPOOL_JOINT = "spool"
BRISTLE_JOINT = "bristle"

DIAGNOSTICS_FIELDS = (
    "tracking_error_m",
    "sliding_variable",
    "u_linear_V",
    "u_robust_V",
    "f_hat",
    "b",
    "u_V",
    "sensor_stale",  # 1.0 when sensor data is stale and the controller commands 0 V
    "setpoint_m",
)
