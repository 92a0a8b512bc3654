"""Optimisation problems: the UAV online path planning problem and benchmark functions.

A problem is anything with ``dim``, ``lower``, ``upper`` and ``evaluate(Y)``; see
:class:`metaopt.core.Problem`. Nothing here imports the optimizers.
"""
