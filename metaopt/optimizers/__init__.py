"""Built-in optimizers; importing this package registers them."""

from metaopt.optimizers import cmaes, de, ga, iwpa, lattice, nevergrad_opt, pso, wpa  # noqa: F401
