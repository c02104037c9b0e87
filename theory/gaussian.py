"""The Gaussian steady state of the Langevin equation (2.5): eqs. (2.7)-(2.8).

Wall units throughout (velocity u*, time nu/u*^2, D in u*^2 per unit time).
"""
import numpy as np

from .validation import positive, symmetric_matrix


def temperature(tau_v, D):
    """Temperature tensor T_ij = tau_v D_ij of eq. (2.8).

    Parameters
    ----------
    tau_v : float or array
        Viscous relaxation time, > 0. An array gives a stack of tensors.
    D : (n, n) array
        Velocity-space diffusion tensor, symmetric positive definite, n = 1, 2, 3.

    Returns
    -------
    T : (..., n, n) array

    Examples
    --------
    >>> temperature(2.0, [[1.0, 0.1], [0.1, 0.5]])
    array([[2. , 0.2],
           [0.2, 1. ]])
    """
    tau = positive(tau_v, "tau_v")
    D = symmetric_matrix(D, "D")
    return tau[..., None, None] * D


def gaussian_pdf(v, T):
    """Normalised Gaussian velocity density of eq. (2.7) in n = 1, 2 or 3 dimensions.

    f(v) = exp(-v_i T^-1_ij v_j / 2) / ((2 pi)^(n/2) det(T)^(1/2)).

    Parameters
    ----------
    v : (..., n) array
        Fluctuating velocities.
    T : (n, n) array
        Temperature tensor, symmetric positive definite.

    Returns
    -------
    f : (...) array

    Notes
    -----
    eq. (2.7) prints the three-dimensional prefactor (2 pi)^(3/2); in n dimensions
    it is (2 pi)^(n/2), which is what makes the density integrate to one.

    Examples
    --------
    >>> float(gaussian_pdf([0.0], [[1.0]]))  # 1 / sqrt(2 pi)
    0.3989422804014327
    """
    T = symmetric_matrix(T, "T")
    n = T.shape[0]
    v = np.asarray(v, dtype=float)
    if v.shape[-1:] != (n,):
        raise ValueError(f"v must have shape (..., {n}) to match T, got {v.shape}")
    L = np.linalg.cholesky(T)
    z = np.linalg.solve(L, v.reshape(-1, n).T).T.reshape(v.shape)
    log_norm = 0.5 * n * np.log(2 * np.pi) + np.sum(np.log(np.diag(L)))
    return np.exp(-0.5 * np.sum(z * z, axis=-1) - log_norm)
