"""Coefficient CNN (paper §II-B.2, §IV-A): geometry image -> (C_D, C_L)."""

from leeway.errors import ImageError  # noqa: F401  (re-exported)
from leeway.registry import VARIANTS  # noqa: F401  (re-exported)


