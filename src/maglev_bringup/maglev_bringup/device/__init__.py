"""The emulated DAQ: the device side of the serial protocol around a simulated rig (no runner, no rclpy)."""
