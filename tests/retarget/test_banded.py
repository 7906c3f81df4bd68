"""The banded system against the same matrix assembled densely."""

import numpy as np

from beat2g1.retarget.banded import BandedSystem


def dense_second_difference(frames: int, nv: int, weights: np.ndarray) -> np.ndarray:
    D = np.zeros((frames - 2, frames))
    for r in range(1, frames - 1):
        D[r - 1, r - 1:r + 2] = [1.0, -2.0, 1.0]
    return np.kron(D.T @ D, np.diag(weights**2))


def test_banded_solve_equals_dense_solve():
    rng = np.random.default_rng(0)
    frames, nv = 9, 5
    blocks = rng.normal(size=(frames, nv, nv))
    blocks = blocks @ np.swapaxes(blocks, 1, 2) + np.eye(nv)
    weights = rng.uniform(0.5, 2.0, nv)
    pairs_t, pairs_i = np.array([0, 3, 3, 7]), np.array([1, 2, 2, 4])
    system = BandedSystem(frames, nv)
    system.add_blocks(blocks)
    system.add_second_differences(weights)
    system.add_first_differences(pairs_t, pairs_i, 3.0)
    dense = dense_second_difference(frames, nv, weights)
    for t in range(frames):
        dense[t * nv:(t + 1) * nv, t * nv:(t + 1) * nv] += blocks[t]
    for t, i in zip(pairs_t, pairs_i, strict=True):
        row = np.zeros(frames * nv)
        row[t * nv + i], row[(t + 1) * nv + i] = -1.0, 1.0
        dense += 3.0 * np.outer(row, row)
    rhs = rng.normal(size=frames * nv)
    np.testing.assert_allclose(BandedSystem.solve(system.factor(), rhs), np.linalg.solve(dense, rhs), atol=1e-10)
    # Fixed frames: zero unknowns, the rest solves the reduced system.
    fixed = [0, 1]
    system.fix(np.array(fixed))
    rhs[:2 * nv] = 0.0
    keep = np.arange(2 * nv, frames * nv)
    expected = np.zeros(frames * nv)
    expected[keep] = np.linalg.solve(dense[np.ix_(keep, keep)], rhs[keep])
    np.testing.assert_allclose(BandedSystem.solve(system.factor(), rhs), expected, atol=1e-10)
