"""Built-in optimizers; importing this package registers them."""

from metaopt.optimizers import iwpa, wpa  # noqa: F401
