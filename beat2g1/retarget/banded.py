"""Block-banded least squares over a clip: the linear algebra of the whole-clip refinement.

Unknowns are one tangent displacement ``d_t`` (``nv`` coordinates) per frame, ordered frame-major.  Terms
couple a frame's coordinates densely, and coordinate ``i`` of frame ``t`` with the same coordinate of frames at
most 2 apart (a second difference), so the matrix is banded with half-bandwidth ``2 nv`` (Cholesky fills
nothing outside it).  :class:`BandedSystem` holds it in LAPACK's lower band storage
(``ab[k, j] = K[j + k, j]``), assembled from

* dense per-frame blocks ``K_tt`` (task Hessians, the Gram matrix ``rho A_t^T A_t`` of per-frame rows),
* per-coordinate second differences ``w_i^2 sum_t (d_{t+1,i} - 2 d_{t,i} + d_{t-1,i})^2``,
* per-coordinate first differences ``rho (d_{t+1,i} - d_{t,i})^2`` of rows that couple two frames,

and solved by a banded Cholesky factorisation (``scipy.linalg.cholesky_banded``): ``O(T nv^3)`` time and
``O(T nv^2)`` memory, linear in the clip length.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_solve_banded, cholesky_banded


def second_difference_weights(frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pentadiagonal ``D^T D`` of the second difference over ``frames`` frames: its diagonal ``(T,)`` and
    first and second subdiagonals ``(T - 1,)``, ``(T - 2,)`` (zeros below 3 frames)."""
    d0, d1, d2 = np.zeros(frames), np.zeros(max(frames - 1, 0)), np.zeros(max(frames - 2, 0))
    if frames >= 3:  # row r = 1 .. T-2 of D has the stencil (1, -2, 1) on frames r-1, r, r+1
        stencil = np.array([1.0, -2.0, 1.0])
        for a in range(3):
            d0[a:frames - 2 + a] += stencil[a] ** 2
        for a in range(2):
            d1[a:frames - 2 + a] += stencil[a] * stencil[a + 1]
        d2[:frames - 2] += stencil[0] * stencil[2]
    return d0, d1, d2


class BandedSystem:
    """``K d = r`` for ``d = (d_0, ..., d_{T-1})``, ``K`` symmetric positive definite and block-banded."""

    def __init__(self, frames: int, nv: int):
        self.frames, self.nv = frames, nv
        self.bandwidth = 2 * nv
        self.band = np.zeros((self.bandwidth + 1, frames * nv))

    def add_blocks(self, blocks: np.ndarray) -> None:
        """Add dense symmetric per-frame blocks ``(T, nv, nv)`` to the diagonal blocks: band row ``k`` holds each
        block's ``k``-th subdiagonal, ``blocks[t, j + k, j]`` at column ``t nv + j``."""
        nv = self.nv
        columns = self.band.reshape(self.bandwidth + 1, self.frames, nv)
        for k in range(nv):
            columns[k, :, :nv - k] += np.diagonal(blocks, offset=-k, axis1=1, axis2=2)

    def add_second_differences(self, weights: np.ndarray) -> None:
        """Add ``sum_t |w (d_{t+1} - 2 d_t + d_{t-1})|^2`` with per-coordinate weights ``w (nv,)``."""
        d0, d1, d2 = second_difference_weights(self.frames)
        w2 = np.asarray(weights, dtype=np.float64) ** 2
        nv = self.nv
        self.band[0] += (d0[:, None] * w2).ravel()
        self.band[nv, :(self.frames - 1) * nv] += (d1[:, None] * w2).ravel()
        self.band[2 * nv, :(self.frames - 2) * nv] += (d2[:, None] * w2).ravel()

    def add_first_differences(self, frame: np.ndarray, coordinate: np.ndarray, weight: float) -> None:
        """Add ``weight (d_{t+1,i} - d_{t,i})^2`` for each ``(t, i)`` of ``frame (n,)``, ``coordinate (n,)``."""
        index = frame * self.nv + coordinate
        np.add.at(self.band[0], index, weight)
        np.add.at(self.band[0], index + self.nv, weight)
        np.add.at(self.band[self.nv], index, -weight)

    def fix(self, frames: np.ndarray) -> None:
        """Make the unknowns of ``frames`` zero: their rows and columns become the identity's (the right-hand
        side must be zero there, see :meth:`solve`)."""
        nv, u = self.nv, self.bandwidth
        for t in np.asarray(frames).tolist():
            lo, hi = t * nv, (t + 1) * nv
            for k in range(u + 1):  # column j in [lo, hi): entries K[j + k, j]; row i: K[i, i - k]
                self.band[k, lo:hi] = 0.0
                start, stop = max(lo - k, 0), max(hi - k, 0)
                self.band[k, start:stop] = 0.0
            self.band[0, lo:hi] = 1.0

    def factor(self) -> np.ndarray:
        """The banded Cholesky factor (lower)."""
        return cholesky_banded(self.band, lower=True, check_finite=False)

    @staticmethod
    def solve(factor: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """``K^{-1} rhs`` for ``rhs (T * nv,)`` with a factor from :meth:`factor`."""
        return cho_solve_banded((factor, True), rhs, check_finite=False)
