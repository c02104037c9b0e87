"""Symmetric 3x3 tensors (D_ij, <v'_i v'_j>) as six components, in one order.

The order is :data:`KEYS` = ``xx, yy, zz, xy, xz, yz``, with matrix indices :data:`PAIRS`;
the flow tables, the configuration's ``D`` and ``D_scale``, and the sampled moments all use it.
"""
import numpy as np

__all__ = ["KEYS", "PAIRS", "to_matrix", "from_matrix"]

#: The six components of a symmetric 3x3 tensor, in the order used throughout.
KEYS = ("xx", "yy", "zz", "xy", "xz", "yz")
#: Matrix indices (i, j) of each component of :data:`KEYS`.
PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def to_matrix(d6):
    """(..., 6) components in the order of :data:`KEYS` -> (..., 3, 3) symmetric tensors."""
    xx, yy, zz, xy, xz, yz = np.moveaxis(d6, -1, 0)
    return np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2)


def from_matrix(a):
    """{key: float} of a (3, 3) array, read from its upper triangle."""
    return {k: float(a[i, j]) for k, (i, j) in zip(KEYS, PAIRS)}
