"""Hard-sphere collisions in the ellipsoidal-statistical BGK model (Holway 1966): closed forms.

The model replaces the collision integral by C(f) = nu (G[f] - f), G the Gaussian with the local n,
mean velocity and covariance Lambda = (1 - b) T_iso I + b T (T_iso = tr T / 3). Its second moments
relax as dT/dt|_coll = nu (Lambda - T) = -nu (1 - b) (T - T_iso I): the trace is kept (elastic) and
the anisotropic part decays at the rate nu (1 - b). For elastic hard spheres of diameter d and unit
mass, Grad's 13-moment closure gives that rate as p / mu = (16/5) chi n d^2 sqrt(pi T_iso), mu the
first Chapman-Enskog viscosity 5 sqrt(T_iso / pi) / (16 d^2) and chi the Enskog factor of the pair
correlation at contact. With nu the hard-sphere collision frequency 4 chi n d^2 sqrt(pi T_iso) (the
mean relative speed 4 sqrt(T_iso / pi) times chi n pi d^2), matching fixes b = 1 - 4/5 = 1/5
(docs/kinetic.md). chi is Carnahan-Starling's (1 - phi/2) / (1 - phi)^3.

:func:`esbgk_homogeneous` is the steady covariance of the homogeneously sheared gas with the
fluctuating force of eq. (2.5) (diffusion D), drag 1/tau_v and shear (eq. 2.1) under this relaxation:

    0 = -(2/tau_v) T + 2 D - shear_rate (e_x e_y^T T + T e_y e_x^T) - nu (1 - b) (T - T_iso I).

Wall units; index 0 = x (streamwise), 1 = y (wall-normal), 2 = z.
"""
import numpy as np

from .validation import DENSEST_PACKING, finite, nonnegative, positive, symmetric_matrix

__all__ = ["ESBGK_B", "enskog_chi", "hard_sphere_collision_frequency", "esbgk_relaxation_rate",
           "esbgk_homogeneous"]

#: Holway's b: nu (1 - b) = p / mu of elastic hard spheres when nu is their collision frequency.
ESBGK_B = 0.2


def enskog_chi(phi):
    """Carnahan-Starling pair correlation at contact, chi = (1 - phi/2) / (1 - phi)^3 (volume fraction phi).

    >>> float(enskog_chi(0.0))
    1.0
    """
    phi = nonnegative(phi, "phi")
    if np.any(phi >= DENSEST_PACKING):
        raise ValueError(f"phi must be below the densest packing {DENSEST_PACKING}, got {float(np.max(phi))!r}")
    return (1.0 - 0.5 * phi) / (1.0 - phi) ** 3


def _rate_coefficient(number_density, d):
    """4 chi n d^2 sqrt(pi): the collision frequency per sqrt(T_iso)."""
    n = nonnegative(number_density, "number_density")
    d = positive(d, "d")
    phi = n * np.pi * d ** 3 / 6.0
    if np.any(phi > DENSEST_PACKING):
        raise ValueError(f"number_density {number_density!r} with d = {d!r} gives the volume fraction "
                         f"{float(np.max(phi)):.3g} > 0.74 (the densest packing): number_density is particles "
                         f"per unit volume, not a particle count")
    return 4.0 * enskog_chi(phi) * n * d ** 2 * np.sqrt(np.pi)


def hard_sphere_collision_frequency(number_density, d, T_iso):
    """Collisions per particle and unit time of hard spheres in a Gaussian gas: 4 chi n d^2 sqrt(pi T_iso).

    ``number_density`` is particles per unit volume (>= 0), T_iso = tr T / 3 (>= 0).

    >>> round(float(hard_sphere_collision_frequency(1e-3, 1.0, 1.0 / np.pi)), 6)   # chi(5.2e-4) = 1.00130
    0.004005
    """
    return _rate_coefficient(number_density, d) * np.sqrt(nonnegative(T_iso, "T_iso"))


def esbgk_relaxation_rate(number_density, d, T_iso):
    """nu (1 - b) = p / mu = (16/5) chi n d^2 sqrt(pi T_iso): the decay rate of T - T_iso I."""
    return (1.0 - ESBGK_B) * hard_sphere_collision_frequency(number_density, d, T_iso)


def esbgk_homogeneous(tau_v, D, shear_rate, number_density, d, branch="cold"):
    """Steady covariance T (3 x 3) of the homogeneously sheared hard-sphere gas (module doc).

    With r = nu (1 - b) = c s, s = sqrt(T_iso), c = (16/5) chi n d^2 sqrt(pi), and a = 2/tau_v + r,
    the balance is linear in T at given s:

        T_yy = (2 D_yy + r T_iso) / a,  T_zz = (2 D_zz + r T_iso) / a,  T_yz = 2 D_yz / a,
        T_xy = (2 D_xy - shear_rate T_yy) / a,  T_xz = (2 D_xz - shear_rate T_yz) / a,
        T_xx = (2 D_xx - 2 shear_rate T_xy + r T_iso) / a,

    and its trace, 3 T_iso = tau_v (tr D - shear_rate T_xy), is the quartic in s

        3 c^2 s^4 + c (12/tau_v - tau_v S^2) s^3 + (12/tau_v^2 - tau_v c^2 tr D) s^2
          - 2 c (2 tr D - tau_v S D_xy) s - (4 tr D / tau_v - 4 S D_xy + 2 tau_v S^2 D_yy) = 0

    (S = shear_rate), negative at s = 0 and positive at infinity, so it has one or three positive
    roots. Three occur at large St_gamma = S tau_v: the shear work grows with T_yy, which collisions
    feed from T_xx, faster than the drag loss (the quenched and ignited states of a sheared
    gas-solid suspension, Tsao & Koch 1995, J. Fluid Mech. 296); the middle one is unstable.
    ``branch="cold"`` (default) returns the smallest root: the state reached from rest (T = 0), and
    the one continuous with :func:`shear_temperature` as number_density -> 0; ``"hot"`` the largest.
    number_density = 0 gives :func:`shear_temperature`.

    Parameters
    ----------
    tau_v : float or array
        Viscous relaxation time, > 0.
    D : (..., 3, 3) array
        Diffusion tensor of the fluctuating force, symmetric positive semi-definite, not zero.
    shear_rate : float or array
        dU/dy.
    number_density : float or array
        Particles per unit volume (>= 0; never a particle count).
    d : float or array
        Particle diameter, > 0.
    branch : {"cold", "hot"}
        The smallest or the largest positive root (the same where there is one).

    Returns
    -------
    T : (..., 3, 3) array

    Examples
    --------
    >>> T = esbgk_homogeneous(2.0, np.diag([3.0, 1.0, 2.0]) / 4, 0.0, 0.0, 1.0)
    >>> np.round(np.diag(T), 12)                          # no collisions: tau_v D
    array([1.5, 0.5, 1. ])
    >>> T = esbgk_homogeneous(2.0, np.diag([3.0, 1.0, 2.0]) / 4, 0.0, 1e3, 0.1)
    >>> np.round(np.diag(T), 3)                           # frequent collisions: nearly isotropic
    array([1.001, 0.999, 1.   ])
    """
    if branch not in ("cold", "hot"):
        raise ValueError(f"branch must be 'cold' or 'hot', got {branch!r}")
    D = np.asarray(finite(D, "D"))
    if D.shape[-2:] != (3, 3):
        raise ValueError(f"D must have shape (..., 3, 3), got {D.shape}")
    for index in np.ndindex(D.shape[:-2]):
        symmetric_matrix(D[index], "D", semidefinite=True, dims=(3,))
    tau = positive(tau_v, "tau_v")
    S = finite(shear_rate, "shear_rate")
    c = (1.0 - ESBGK_B) * _rate_coefficient(number_density, d)
    tau, S, c = np.broadcast_arrays(tau, S, c)
    shape = np.broadcast_shapes(D.shape[:-2], tau.shape)
    D = np.broadcast_to(D, shape + (3, 3))
    tau, S, c = (np.broadcast_to(a, shape) for a in (tau, S, c))
    trD = np.trace(D, axis1=-2, axis2=-1)
    if np.any(trD <= 0):
        raise ValueError("D must not be zero (its trace sets the temperature)")
    s = _root(tau, S, c, trD, D[..., 0, 1], D[..., 1, 1], branch == "hot")
    return _covariance(tau, S, c * s, s * s, D)


def _root(tau, S, c, trD, Dxy, Dyy, hot):
    """Smallest (largest if ``hot``) positive real root s of the quartic of :func:`esbgk_homogeneous`."""
    T0 = (tau * trD - tau ** 2 * S * Dxy + 0.5 * tau ** 3 * S ** 2 * Dyy) / 3.0   # c = 0: shear_temperature
    out = np.array(np.sqrt(T0), dtype=float, ndmin=1).reshape(np.shape(T0))
    coll = np.asarray(c > 0)
    if not np.any(coll):
        return out
    cc, tt, ss, tr, dxy, dyy = (a[coll] for a in (c, tau, S, trD, Dxy, Dyy))
    coef = np.stack([3 * cc ** 2, cc * (12 / tt - tt * ss ** 2), 12 / tt ** 2 - tt * cc ** 2 * tr,
                     -2 * cc * (2 * tr - tt * ss * dxy), -(4 * tr / tt - 4 * ss * dxy + 2 * tt * ss ** 2 * dyy)], -1)
    lead = coef[..., 0:1]
    comp = np.zeros(coef.shape[:-1] + (4, 4))
    comp[..., 0, :] = -coef[..., 1:] / lead
    comp[..., 1, 0] = comp[..., 2, 1] = comp[..., 3, 2] = 1.0
    roots = np.linalg.eigvals(comp)
    real = (np.abs(roots.imag) <= 1e-9 * np.abs(roots)) & (roots.real > 0)
    s = np.max(np.where(real, roots.real, -np.inf), -1) if hot else np.min(np.where(real, roots.real, np.inf), -1)
    for _ in range(3):                                  # polish by Newton (Horner)
        f = (((coef[..., 0] * s + coef[..., 1]) * s + coef[..., 2]) * s + coef[..., 3]) * s + coef[..., 4]
        df = ((4 * coef[..., 0] * s + 3 * coef[..., 1]) * s + 2 * coef[..., 2]) * s + coef[..., 3]
        s = s - np.where(df != 0, f / np.where(df != 0, df, 1.0), 0.0)
    out = out.copy()
    out[coll] = s
    return out[()]


def _covariance(tau, S, r, Ti, D):
    """T from the linear balance at given r = nu (1 - b) and T_iso (the formulas of esbgk_homogeneous)."""
    a = 2.0 / tau + r
    T = np.empty(D.shape)
    T[..., 1, 1] = (2 * D[..., 1, 1] + r * Ti) / a
    T[..., 2, 2] = (2 * D[..., 2, 2] + r * Ti) / a
    T[..., 1, 2] = T[..., 2, 1] = 2 * D[..., 1, 2] / a
    T[..., 0, 1] = T[..., 1, 0] = (2 * D[..., 0, 1] - S * T[..., 1, 1]) / a
    T[..., 0, 2] = T[..., 2, 0] = (2 * D[..., 0, 2] - S * T[..., 1, 2]) / a
    T[..., 0, 0] = (2 * D[..., 0, 0] - 2 * S * T[..., 0, 1] + r * Ti) / a
    return T
