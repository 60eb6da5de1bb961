"""Rig kinds from outside the built-in registry, as a user's own package would hold them."""
