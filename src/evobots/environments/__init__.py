"""Environments to evolve in (x², OneMax, a Python function, the light field, the quadruped,
the creature, symbolic cases),
one module each; :data:`evobots.registry.ENVIRONMENTS` names them."""
