"""The closed loop without ROS: the plan's stages stepped in one process (Python, or compiled with numba),
and the per-sample record both it and the node graph fill."""
