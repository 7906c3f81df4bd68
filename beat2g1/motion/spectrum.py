"""Spectral energy of joint motion above a cutoff frequency (the high-frequency filter's statistic).

With ``T`` frames at ``fps``, the analysed signal of joint ``j`` is its velocity (``signal = "velocity"``)
``x_tj = (q_{t+1,j} - q_tj) fps`` (``n = T - 1`` samples) or its angle (``signal = "position"``, ``n = T``).
Each column has its mean removed, is multiplied by a Hann window (``window = "hann"``; ``"none"`` for a
rectangular one) and Fourier transformed:

    P_j(f_k) = |sum_t w_t x_tj exp(-2 pi i k t / n)|^2,   f_k = k fps / n,  k = 1..n/2

:func:`band_energy` returns ``sum_{f_k > cutoff} P_j`` and ``sum_k P_j`` per joint; pooled over joints,
their ratio is the share of energy above the cutoff (:func:`high_frequency_share`).
"""

from __future__ import annotations

import numpy as np


def band_energy(q: np.ndarray, fps: float, cutoff_hz: float, signal: str = "velocity",
                window: str = "hann") -> tuple[np.ndarray, np.ndarray]:
    """``(high (J,), total (J,))`` spectral energy of each column of ``q (T, J)`` above the cutoff and in all.

    Both are zero when the analysed signal has fewer than 4 samples.
    """
    q = np.asarray(q, dtype=np.float64)
    x = np.diff(q, axis=0) * fps if signal == "velocity" else q
    n = x.shape[0]
    if n < 4:
        return np.zeros(q.shape[1]), np.zeros(q.shape[1])
    x = x - x.mean(axis=0)
    if window == "hann":
        x = x * np.hanning(n)[:, None]
    power = np.abs(np.fft.rfft(x, axis=0)) ** 2
    high_band = np.fft.rfftfreq(n, 1.0 / fps) > cutoff_hz
    return power[high_band].sum(axis=0), power[1:].sum(axis=0)


def high_frequency_share(q: np.ndarray, fps: float, cutoff_hz: float = 6.0, signal: str = "velocity",
                         window: str = "hann") -> float:
    """Share (1) of the pooled joint-motion energy of ``q (T, J)`` above ``cutoff_hz``; 0 for a still signal."""
    high, total = band_energy(q, fps, cutoff_hz, signal, window)
    # Below ~1e-20 (rad/s)^2 of total energy per frame the signal is still: round-off has no share.
    return float(high.sum() / total.sum()) if total.sum() > 1e-20 * len(q) else 0.0
