"""Design-of-experiments samplers on the unit cube: grid, random, Latin hypercube, Sobol (seeded).

Sobol: Gray-code construction (Antonov-Saleev) with the Joe-Kuo direction numbers (new-joe-kuo-6.21201)
for the first 16 dimensions; the first point (the origin) is skipped as usual. Unscrambled, so it
matches other unscrambled Sobol implementations point for point (tests compare with scipy).
"""
from __future__ import annotations

import numpy as np

# (s, a, m_1..m_s) for dimensions 2..16 (dimension 1 is the van der Corput sequence)
_JOE_KUO = [
    (1, 0, (1,)), (2, 1, (1, 3)), (3, 1, (1, 3, 1)), (3, 2, (1, 1, 1)), (4, 1, (1, 1, 3, 3)),
    (4, 4, (1, 3, 5, 13)), (5, 2, (1, 1, 5, 5, 17)), (5, 4, (1, 1, 5, 5, 5)), (5, 7, (1, 1, 7, 11, 19)),
    (5, 11, (1, 1, 5, 1, 1)), (5, 13, (1, 1, 1, 3, 11)), (5, 14, (1, 3, 5, 5, 31)), (6, 1, (1, 3, 3, 9, 7, 49)),
    (6, 13, (1, 1, 1, 15, 21, 21)), (6, 16, (1, 3, 1, 13, 27, 49)),
]
MAX_SOBOL_DIM = 1 + len(_JOE_KUO)
_BITS = 52


def _directions(dim: int) -> np.ndarray:
    v = np.zeros((dim, _BITS), dtype=np.uint64)
    for i in range(_BITS):
        v[0, i] = np.uint64(1) << np.uint64(_BITS - 1 - i)
    for d in range(1, dim):
        s, a, m = _JOE_KUO[d - 1]
        for i in range(s):
            v[d, i] = np.uint64(m[i]) << np.uint64(_BITS - 1 - i)
        for i in range(s, _BITS):
            x = v[d, i - s] ^ (v[d, i - s] >> np.uint64(s))
            for k in range(1, s):
                if (a >> (s - 1 - k)) & 1:
                    x ^= v[d, i - k]
            v[d, i] = x
    return v


def sobol(n: int, dim: int) -> np.ndarray:
    """First ``n`` points (after the origin) of the ``dim``-dimensional Sobol sequence.

    Point k (k = 1 .. n) is the XOR of the direction numbers selected by the bits of its Gray code
    g(k) = k ^ (k >> 1), which is what the one-at-a-time Gray-code recursion produces; here as array code
    (one pass per bit, no loop over points)."""
    if dim > MAX_SOBOL_DIM:
        raise ValueError(f"Sobol sampling supports up to {MAX_SOBOL_DIM} parameters")
    v = _directions(dim)
    k = np.arange(1, n + 1, dtype=np.uint64)
    gray = k ^ (k >> np.uint64(1))
    x = np.zeros((n, dim), dtype=np.uint64)
    for j in range(max(int(n).bit_length(), 1)):
        bit = ((gray >> np.uint64(j)) & np.uint64(1)).astype(bool)
        x[bit] ^= v[:, j]
    return x.astype(np.float64) * (1.0 / float(1 << _BITS))


def latin_hypercube(n: int, dim: int, rng: np.random.Generator) -> np.ndarray:
    cut = (np.arange(n)[:, None] + rng.random((n, dim))) / n
    for d in range(dim):
        cut[:, d] = cut[rng.permutation(n), d]
    return cut


def grid(levels: list[int]) -> np.ndarray:
    axes = [np.linspace(0.0, 1.0, L) if L > 1 else np.array([0.5]) for L in levels]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.reshape(-1) for m in mesh], axis=1)


def sample(method: str, n: int, dim: int, seed: int, grid_levels: list[int] | None = None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if method == "grid":
        levels = grid_levels or [max(2, round(n ** (1.0 / dim)))] * dim
        return grid(levels)
    if method == "random":
        return rng.random((n, dim))
    if method == "lhs":
        return latin_hypercube(n, dim, rng)
    if method == "sobol":
        return sobol(n, dim)
    raise ValueError(method)

