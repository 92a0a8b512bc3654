"""Hydra configuration files of metaopt, shipped as package data (``pkg://metaopt.conf``)."""
