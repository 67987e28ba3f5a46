"""Summary statistics reported by benchmarks and evaluations (median and 95th percentile)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

__all__ = ["median_p95"]


def median_p95(values: Iterable[float], digits: int | None = 3) -> dict[str, float]:
    """``{"median": …, "p95": …}`` of ``values``, rounded to ``digits`` (None: not rounded)."""
    array = np.asarray(list(values), dtype=float)
    stats = {"median": float(np.median(array)), "p95": float(np.percentile(array, 95))}
    return stats if digits is None else {k: round(v, digits) for k, v in stats.items()}
