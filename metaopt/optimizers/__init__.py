"""Built-in optimizers; importing this package registers them."""

from metaopt.optimizers import convex, de, ga, iwpa, pso, wpa  # noqa: F401
