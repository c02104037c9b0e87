"""The Ornstein-Uhlenbeck process of eq. (2.5), with and without homogeneous mean shear.

For the fluctuating velocity v' in a uniform shear U = shear_rate * y e_x (the shear
term of eq. 2.1, no collisions)

    dv' = A v' dt + F dt,   A = -I / tau_v - shear_rate e_x e_y^T,   <F F> = 2 D delta,

whose Fokker-Planck equation is eq. (2.3) plus shear_rate d(v'_y f)/dv'_x. Since
N = e_x e_y^T is nilpotent (N^2 = 0), exp(A t) = exp(-t/tau_v) (I - shear_rate t N),
and every moment below is a finite closed form; tests check them against
``scipy.linalg.expm`` quadrature and ``solve_continuous_lyapunov``.

Wall units throughout. Index 0 is x (streamwise), 1 is y (wall-normal), 2 is z.
"""
from math import factorial

import numpy as np

from .validation import finite, nonnegative, positive, symmetric_matrix


def _shear_matrix(n, shear_rate):
    if n < 2 and shear_rate != 0:
        raise ValueError("shear_rate != 0 needs at least two velocity components (x and y)")
    N = np.zeros((n, n))
    if n >= 2:
        N[0, 1] = 1.0
    return N


def _moments_of_exp(t, a, kmax=2):
    """I_k(t) = int_0^t s^k exp(-a s) ds for k = 0..kmax, stable for small a t."""
    from scipy.special import gammainc   # here: importing ffs.theory (ffs.particles does) imports no scipy
    x = a * np.asarray(t, dtype=float)
    # k!/a^(k+1) (1 - exp(-x) sum_{j<=k} x^j/j!) = k!/a^(k+1) P(k+1, x), P the regularised gamma
    return [factorial(k) / a ** (k + 1) * gammainc(k + 1, x) for k in range(kmax + 1)]


def propagator(t, tau_v, n, shear_rate=0.0):
    """exp(A t): the mean of v'(t) is propagator @ v'(0).

    Returns an array of shape t.shape + (n, n).
    """
    tau = positive(tau_v, "tau_v")
    t = nonnegative(t, "t")
    N = _shear_matrix(n, shear_rate)
    decay = np.exp(-t / tau)[..., None, None]
    return decay * (np.eye(n) - shear_rate * t[..., None, None] * N)


def ou_mean(t, tau_v, initial_mean, shear_rate=0.0):
    """Mean fluctuating velocity at time t from ``initial_mean`` (shape (n,)).

    Examples
    --------
    >>> ou_mean(1.0, 1.0, [1.0])
    array([0.36787944])
    """
    _scalar_tau(tau_v, "ou_mean")
    m0 = finite(initial_mean, "initial_mean")
    if m0.ndim != 1 or m0.size not in (1, 2, 3):
        raise ValueError(f"initial_mean must have shape (n,), n = 1, 2, 3, got {m0.shape}")
    P = propagator(t, tau_v, m0.size, shear_rate)
    return P @ m0


def _scalar_tau(tau_v, name):
    """tau_v of the OU closed forms: one positive number. A matrix here is D passed in the
    solver order of kinetic.solve_transient(tau_v, D, initial_covariance, times)."""
    a = np.asarray(tau_v, dtype=float)
    if a.ndim != 0:
        raise ValueError(f"{name}(t, tau_v, D, ...): tau_v must be one number, got an array of shape {a.shape}; "
                         "the closed forms take the time first (kinetic.solve_transient takes it after the "
                         "initial covariance, see ffs.theory notes)")
    return float(positive(a, "tau_v"))


def ou_covariance(t, tau_v, D, initial_covariance=None, shear_rate=0.0):
    """Covariance of v'(t) from a Gaussian start of covariance ``initial_covariance``.

    Sigma(t) = P Sigma0 P^T + int_0^t P(s) 2D P(s)^T ds, with P(s) = exp(A s).

    Parameters
    ----------
    t : float or array
        Times >= 0.
    tau_v : float
        Relaxation time > 0.
    D : (n, n) array
        Diffusion tensor, symmetric positive semi-definite.
    initial_covariance : (n, n) array, optional
        Covariance at t = 0 (zero when omitted: a deterministic start).
    shear_rate : float
        Uniform mean shear rate dU/dy (needs n >= 2).

    Returns
    -------
    Sigma : t.shape + (n, n) array

    Notes
    -----
    With a = 2/tau_v and I_k = int_0^t s^k e^{-a s} ds the noise part is
    2 D I_0 - shear_rate I_1 (N 2D + 2D N^T) + shear_rate^2 I_2 N 2D N^T. As t -> inf it
    tends to :func:`shear_temperature`; with shear_rate = 0 to tau_v D (eq. 2.8).

    Examples
    --------
    >>> float(ou_covariance(1e9, 2.0, [[0.5]])[0, 0])  # tau_v D
    1.0
    """
    tau = _scalar_tau(tau_v, "ou_covariance")
    D = symmetric_matrix(D, "D", semidefinite=True)
    n = D.shape[0]
    S0 = np.zeros((n, n)) if initial_covariance is None else symmetric_matrix(
        initial_covariance, "initial_covariance", semidefinite=True)
    if S0.shape != D.shape:
        raise ValueError(f"initial_covariance must have shape {D.shape}, got {S0.shape}")
    t = nonnegative(t, "t")
    N = _shear_matrix(n, shear_rate)
    P = propagator(t, tau, n, shear_rate)
    I0, I1, I2 = _moments_of_exp(t, 2.0 / tau)
    twoD = 2.0 * D
    noise = (I0[..., None, None] * twoD
             - shear_rate * I1[..., None, None] * (N @ twoD + twoD @ N.T)
             + shear_rate ** 2 * I2[..., None, None] * (N @ twoD @ N.T))
    return P @ S0 @ np.swapaxes(P, -1, -2) + noise


def ou_step_covariance(h, tau_v, D, shear_rate=0.0):
    """Exact covariance of the random part of one step of length h (frozen D, mean flow).

    Without shear this is tau_v D (1 - exp(-2 h / tau_v)); the update of an exact OU
    step is v'(t + h) = exp(-h/tau_v) v'(t) + xi with xi ~ N(0, this).
    """
    return ou_covariance(h, tau_v, D, None, shear_rate)


def shear_temperature(tau_v, D, shear_rate):
    """Steady covariance of dv' = -v'/tau_v dt - shear_rate v'_y e_x dt + F dt (no collisions).

    Solves A T + T A^T + 2 D = 0 in closed form:

        T_yy = tau_v D_yy,  T_zz = tau_v D_zz,  T_yz = tau_v D_yz,
        T_xy = tau_v D_xy - shear_rate tau_v^2 D_yy / 2,
        T_xz = tau_v D_xz - shear_rate tau_v^2 D_yz / 2,
        T_xx = tau_v D_xx - shear_rate tau_v^2 D_xy + shear_rate^2 tau_v^3 D_yy / 2.

    In terms of St_gamma = shear_rate tau_v, T_xx = tau_v D_xx - St_gamma tau_v D_xy
    + (St_gamma^2 / 2) tau_v D_yy: the collisionless form of the mechanism (b) of
    section 5.1 (compare the fitted law of fig. 22).

    Parameters
    ----------
    tau_v : float
    D : (n, n) array, n = 2 or 3
    shear_rate : float

    Returns
    -------
    T : (n, n) array; shear_rate = 0 gives tau_v * D.

    Examples
    --------
    >>> shear_temperature(1.0, [[0.0, 0.0], [0.0, 1.0]], 2.0)
    array([[ 2., -1.],
           [-1.,  1.]])
    """
    tau = float(positive(tau_v, "tau_v"))
    D = symmetric_matrix(D, "D", semidefinite=True, dims=(2, 3))
    g = float(finite(shear_rate, "shear_rate"))
    T = tau * D.copy()
    T[0, 1] = T[1, 0] = tau * D[0, 1] - 0.5 * g * tau ** 2 * D[1, 1]
    if D.shape[0] == 3:
        T[0, 2] = T[2, 0] = tau * D[0, 2] - 0.5 * g * tau ** 2 * D[1, 2]
    T[0, 0] = tau * D[0, 0] - g * tau ** 2 * D[0, 1] + 0.5 * g ** 2 * tau ** 3 * D[1, 1]
    return T
