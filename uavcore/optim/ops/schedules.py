"""Population-size schedules (LPSR)."""

from __future__ import annotations

import math

__all__ = ["lpsr_agsk", "lpsr_linear"]


def lpsr_linear(nfes: int, max_nfes: int, n_max: int, n_min: int) -> int:
    """Linear population-size reduction: ``round((n_min - n_max) / max_nfes * nfes + n_max)``."""
    return int(round((n_min - n_max) / max_nfes * nfes + n_max))


def lpsr_agsk(nfes: int, max_nfes: int, n_max: int, n_min: int) -> int:
    """AGSK's nonlinear reduction: ``round((n_min - n_max) * t^(1 - t) + n_max)``, ``t = nfes / max_nfes``."""
    t = min(max(nfes / max_nfes, 0.0), 1.0)
    return int(round((n_min - n_max) * math.pow(t, 1.0 - t) + n_max))
