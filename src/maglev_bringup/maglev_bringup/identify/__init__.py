"""Identification: a rig's parameters fitted to a recorded run (``maglev identify``)."""
