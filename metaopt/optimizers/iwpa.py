"""Improved Wolf Pack Algorithm (IWPA), the paper's section 4.2.

IWPA runs WPA's steps unchanged (see :mod:`metaopt.optimizers.wpa`); only two parameters vary with the
iteration k:

- step phase (eq. 17): every step of eq. 16 is divided by e^(k/k_max), coarse early and fine late;
- direction phase (eq. 18): the scouts probe h' = h * ceil(ln(k_max/k + 1)) directions, from 6h at
  k = 1 down to h at k = k_max with the paper's k_max = 200. ``direction_phase_form="alone"`` takes the
  other reading of the paper, h' = ceil(ln(k_max/k + 1)). The documentation's figures use ``scaled``.

Both are switchable, so ``iwpa`` with both off is exactly ``wpa`` (a test checks it bit for bit).
"""

from __future__ import annotations

from dataclasses import dataclass

from metaopt.optimizers.wpa import WPA
from metaopt.registry import register


@register("iwpa")
@dataclass(kw_only=True)
class IWPA(WPA):
    """WPA with both phase factors on by default; every WPA parameter applies."""

    step_phase: bool = True
    direction_phase: bool = True
