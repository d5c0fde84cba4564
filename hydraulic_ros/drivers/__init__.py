"""DAQ side of the rig, ROS-free: UDP protocol, calibration, transport, command safety, device emulator."""
