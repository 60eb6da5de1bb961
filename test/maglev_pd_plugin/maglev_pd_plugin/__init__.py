"""A PD controller type for the maglev stack, from outside its repository (docs/extending.md)."""
