"""Validation of the physical inputs shared by the steady and transient solvers.

Every error is a ValueError naming the argument and the reason, raised before any work.
"""
import numpy as np

from ffs.theory.validation import positive, symmetric_matrix


def physics(tau_v, D, shear_rate, u):
    """Return (tau_v, D, shear_rate, u) as floats/arrays after checking them."""
    tau = np.asarray(positive(tau_v, "tau_v"))
    if tau.ndim != 0:
        raise ValueError(f"tau_v must be a scalar, got shape {tau.shape}")
    D = symmetric_matrix(D, "D")
    n = D.shape[0]
    g = np.asarray(shear_rate, dtype=float)
    if g.ndim != 0 or not np.isfinite(g):
        raise ValueError(f"shear_rate must be a finite scalar, got {shear_rate!r}")
    if n < 2 and g != 0:
        raise ValueError("shear_rate != 0 needs at least two velocity components (D of shape (2, 2) or (3, 3))")
    u = np.zeros(n) if u is None else np.asarray(u, dtype=float)
    if u.shape != (n,) or not np.all(np.isfinite(u)):
        raise ValueError(f"u must be a finite mean velocity of shape ({n},), got {u!r}")
    return float(tau), D, float(g), u


def drift_matrix(tau_v, n, shear_rate):
    """A of dv = (A v + u / tau_v) dt + F dt: A = -I / tau_v - shear_rate e_x e_y^T."""
    A = -np.eye(n) / tau_v
    if n >= 2:
        A[0, 1] -= shear_rate
    return A


def steady_mean(tau_v, shear_rate, u):
    """Steady mean velocity: the solution m of A m + u / tau_v = 0."""
    A = drift_matrix(tau_v, u.size, shear_rate)
    return np.linalg.solve(A, -u / tau_v)
