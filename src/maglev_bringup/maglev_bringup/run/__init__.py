"""Running a plan: the node graph lockstep or on the wall clock, composed or one process per node, on one
host or one side of two; the processes, their environment and their ordered stop."""
