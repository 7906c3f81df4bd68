"""95% intervals for dataset-level scores.

* **cluster bootstrap over takes** (per-clip metrics): clips cut from one take share speaker, topic and
  recording, so they are not independent; each resample draws takes with replacement and keeps all their
  clips.  Every per-clip metric here is a ratio of sums (a frame- or interval-weighted mean), so a resample
  is a weight vector over clips and all resamples are one matrix product.
* **repeated fixed-size subsets** (FGD): a Fréchet distance needs a covariance, so clips are drawn without
  replacement (a fixed fraction of them) and the distance is recomputed on each subset.  The spread
  describes FGD at that subset size, which is biased above the full-set value; the size is recorded.

Intervals are percentile intervals of the resampled values (NaN resamples ignored).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np


def percentile_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float] | None:
    """``(low, high)`` percentiles enclosing ``level`` of the finite ``values``; None if there are none."""
    finite = np.asarray(values, dtype=np.float64)
    finite = finite[np.isfinite(finite)]
    if finite.size == 0:
        return None
    tail = 50.0 * (1.0 - level)
    low, high = np.percentile(finite, [tail, 100.0 - tail])
    return float(low), float(high)


def cluster_weights(clusters: np.ndarray, resamples: int, seed: int) -> np.ndarray:
    """``(resamples, n)`` clip weights: how often each clip's cluster was drawn in each resample.

    Each resample draws ``C`` clusters with replacement from the ``C`` distinct labels of ``clusters (n,)``.
    """
    labels, index = np.unique(np.asarray(clusters), return_inverse=True)
    rng = np.random.default_rng(seed)
    counts = rng.multinomial(labels.size, np.full(labels.size, 1.0 / labels.size), size=resamples)
    return counts[:, index].astype(np.float64)


def cluster_bootstrap(clusters: np.ndarray, columns: Mapping[str, np.ndarray],
                      statistic: Callable[[Mapping[str, np.ndarray]], np.ndarray], resamples: int = 1000,
                      seed: int = 0, level: float = 0.95) -> tuple[float, float] | None:
    """Percentile interval of ``statistic`` over cluster-bootstrap resamples of per-clip sums.

    Args:
        clusters: ``(n,)`` cluster label of each clip (its take).
        columns: per-clip additive quantities ``(n,)`` (e.g. ``value x frames`` and ``frames``; NaN not allowed).
        statistic: maps the resampled sums ``{name: (R,)}`` to ``(R,)`` values (ratios, gaps, ...).
    """
    weights = cluster_weights(clusters, resamples, seed)
    sums = {name: weights @ np.asarray(column, dtype=np.float64) for name, column in columns.items()}
    with np.errstate(invalid="ignore", divide="ignore"):
        return percentile_interval(statistic(sums), level)


def subset_interval(units: int, statistic: Callable[[np.ndarray], float], size: int, repeats: int = 200,
                    seed: int = 0, level: float = 0.95) -> tuple[float, float] | None:
    """Percentile interval of ``statistic(indices)`` over ``repeats`` random subsets of ``size`` of ``units``
    units drawn without replacement; None when ``size`` is not in ``2..units``."""
    if not 2 <= size <= units:
        return None
    rng = np.random.default_rng(seed)
    values = [statistic(np.sort(rng.choice(units, size=size, replace=False))) for _ in range(repeats)]
    return percentile_interval(np.asarray(values), level)
