"""What a run leaves, read without ROS: metrics, reports, exports, bags, message accounting, the device
twin and the landing after a fault. Works on a laptop with no ROS installed (no rclpy import)."""
