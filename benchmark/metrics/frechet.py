"""Fréchet distance between two Gaussians fitted to feature sets (the FGD's last step)."""

from __future__ import annotations

import numpy as np
from scipy import linalg

#: Added to both covariances, always (as EMAGE's current evaluation code does before the matrix square root).
EPSILON = 1e-6


def gaussian(features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean ``(D,)`` and sample covariance ``(D, D)`` (ddof 1) of ``features (N, D)``, N >= 2."""
    features = np.asarray(features, dtype=np.float64)
    if features.ndim != 2 or features.shape[0] < 2:
        raise ValueError(f"features: expected shape (N >= 2, D), got {features.shape}")
    return features.mean(axis=0), np.cov(features, rowvar=False).reshape(features.shape[1], features.shape[1])


def frechet_distance(mu1: np.ndarray, sigma1: np.ndarray, mu2: np.ndarray, sigma2: np.ndarray,
                     epsilon: float = EPSILON) -> float:
    """Fréchet distance of ``N(mu1, S1 + eps I)`` and ``N(mu2, S2 + eps I)``, in squared feature units:
    ``|mu1 - mu2|^2 + tr(S1 + eps I) + tr(S2 + eps I) - 2 tr sqrt((S1 + eps I)(S2 + eps I))``.

    The regulariser keeps the square root defined for rank-deficient covariances.  EMAGE adds it inside the
    root only, which gives ``d(X, X) = -2 eps D``; here it is in the traces as well, so identical sets give 0.

    The tiny imaginary part ``sqrtm`` can return from round-off is dropped; a large one means the
    covariances are not positive semi-definite and raises ``ValueError``.
    """
    mu1, mu2 = np.atleast_1d(mu1).astype(np.float64), np.atleast_1d(mu2).astype(np.float64)
    sigma1, sigma2 = np.atleast_2d(sigma1).astype(np.float64), np.atleast_2d(sigma2).astype(np.float64)
    if mu1.shape != mu2.shape or sigma1.shape != sigma2.shape or sigma1.shape != (mu1.size, mu1.size):
        shapes = ", ".join(str(a.shape) for a in (mu1, sigma1, mu2, sigma2))
        raise ValueError(f"frechet_distance: expected means (D,) and covariances (D, D), got {shapes}")
    offset = epsilon * np.eye(mu1.size)
    root = linalg.sqrtm((sigma1 + offset) @ (sigma2 + offset))
    if np.iscomplexobj(root):
        if np.abs(root.imag).max() > 1e-3 * max(1.0, np.abs(root.real).max()):
            raise ValueError("frechet_distance: covariances are not positive semi-definite (complex square root)")
        root = root.real
    diff = mu1 - mu2
    distance = diff @ diff + np.trace(sigma1 + offset) + np.trace(sigma2 + offset) - 2.0 * np.trace(root)
    return max(0.0, float(distance))  # round-off can leave -1e-12 for identical sets
