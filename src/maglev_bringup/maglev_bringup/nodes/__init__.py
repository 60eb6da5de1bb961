"""The nodes bringup adds to a graph: the container that composes stages into one process, the run's
monitor (record, bag, accounting) and the recorders. They import no runner."""
