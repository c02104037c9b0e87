"""Section 5.1: the radial (cross-stream) velocity distribution induced by collisions.

Particles with streamwise fluctuations only (eq. 5.1, a Gaussian of variance T_xx in v_x)
collide; the cross-stream speed v_r = sqrt(v_y^2 + v_z^2) they acquire relaxes by drag.
f(v_r) is a probability density in the (v_y, v_z) plane, normalised with the measure
2 pi v_r dv_r (eq. 5.17). Wall units throughout.

The balance (5.2), -(1/(tau_v v_r)) d(v_r^2 f)/dv_r = N_in - N_out, is written here in
the self-consistent normalisation derived in docs/theory.md (section 5), which reproduces
the second line of eq. (5.15) and eqs. (5.16)-(5.17):

    N_in(v_r)  = eps / (2 pi T_xx tau_v) exp(-v_r^2 / 2T_xx) K0(v_r^2 / 2T_xx),
    N_out(v_r) = (eps / tau_v) f(v_r),
    eps        = 2 tau_v n d^2 sqrt(pi T_xx)          (tau_v times the collision frequency),

so that 2 pi int v_r N_in dv_r = eps / tau_v = 2 pi int v_r N_out dv_r. Printed eqs. (5.11),
(5.12), (5.14), (5.15, first line), (5.18), (5.19) and (5.21) differ from these by factors
of 2, the argument of K0, n versus n^2 or a missing term: see docs/theory.md.

Every quantity here depends on v_r only through v_r / sqrt(T_xx): with a = v_r^2 / 2T_xx,

    f(v_r) = eps / (4 pi T_xx) a^(eps/2 - 1) J(a),   J(a) = int_a^inf x^(-eps/2) e^(-x) K0(x) dx,

which is eq. (5.16) after the substitution x = s^2 / 2T_xx. J is evaluated by composite
Gauss-Legendre quadrature: in log x on [a, 1] (where the integrand is analytic in log x
and the log and power singularities at x = 0 are harmless), in x on [max(a, 1), max(a, 1) + 20]
(the rest is below e^-40 relative). The relative error is ~1e-14 for v_r from 1e-6
to 10 sqrt(T_xx) and eps <= 30, 2e-12 at eps = 50 (tests/theory/test_radial.py compares
with scipy.integrate.quad). scipy.special is imported in the functions that use it: importing
ffs.theory, as ffs.particles does, imports no scipy.special.
"""
import numpy as np

from .validation import finite, nonnegative, number_density_of_spheres, positive

_EULER_GAMMA = 0.57721566490153286061
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(16)
_NODES.setflags(write=False)
_WEIGHTS.setflags(write=False)
_TAIL = 20.0  # int beyond max(a, 1) + _TAIL is below exp(-2 _TAIL) = 4e-18 relative
_CHUNK = 4096  # points per vectorised block (bounds the memory of the node arrays)
EPS_MAX = 50.0  # largest eps radial_pdf accepts (relative error 2e-12 there, 1e-14 for eps <= 30)


def _kernel(x):
    """exp(-x) K0(x), overflow-free via k0e."""
    from scipy.special import k0e
    return k0e(x) * np.exp(-2.0 * x)


def _collision_kernel(v_r, T_xx):
    """exp(-x) K0(x) with x = v_r^2 / (2 T_xx)."""
    return _kernel(v_r ** 2 / (2.0 * T_xx))


def _scaled_tail(a, eps):
    """exp(2a) int_a^{a + 20} x^(-eps/2) e^(-x) K0(x) dx for a >= 1 (1-D arrays of equal shape).

    The integrand (a + t)^(-eps/2) k0e(a + t) e^(-2t) is analytic at distance >= a >= 1
    from [0, 20]: unit panels of 16 Gauss points give ~1e-16.
    """
    from scipy.special import k0e
    mid = np.arange(_TAIL) + 0.5
    t = (mid[:, None] + 0.5 * _NODES[None, :]).ravel()
    w = np.tile(0.5 * _WEIGHTS, mid.size)
    x = a[:, None] + t[None, :]
    return np.sum(w * x ** (-0.5 * eps[:, None]) * k0e(x) * np.exp(-2.0 * t), axis=-1)


def _inner_scaled(a, eps):
    """a^(eps/2-1) int_a^1 x^(-eps/2) e^(-x) K0(x) dx for 0 < a < 1, in xi = log x (1-D arrays).

    The factor a^(eps/2-1) is taken inside as exp((xi - log a)(1 - eps/2)), which stays
    between a^(eps/2-1) and 1, so nothing overflows for large eps or tiny a.
    """
    la = np.log(a)
    panels = max(1, int(np.ceil(-la.min())))  # panel width <= 1 in log x
    s = ((np.arange(panels)[:, None] + 0.5 * (_NODES[None, :] + 1.0)) / panels).ravel()
    w = np.tile(0.5 * _WEIGHTS, panels) / panels
    xi = la[:, None] * (1.0 - s[None, :])  # from log a to 0
    integrand = np.exp((xi - la[:, None]) * (1.0 - 0.5 * eps[:, None])) * _kernel(np.exp(xi))
    return -la * np.sum(w * integrand, axis=-1)


def _scaled_pdf(a, eps):
    """a^(eps/2-1) J(a), i.e. f(v_r) 4 pi T_xx / eps (1-D arrays, a > 0).

    a >= 1: exp((eps/2-1) log a - 2a) times the e^(2a)-scaled tail (underflows to 0 gracefully);
    a < 1: the scaled inner part plus a^(eps/2-1) J(1).
    """
    out = np.empty_like(a)
    big = a >= 1.0
    if np.any(big):
        ab, eb = a[big], eps[big]
        out[big] = np.exp((0.5 * eb - 1.0) * np.log(ab) - 2.0 * ab) * _scaled_tail(ab, eb)
    small = ~big
    if np.any(small):
        asm, es = a[small], eps[small]
        j1 = np.exp(-2.0) * _scaled_tail(np.ones_like(asm), es)  # J(1)
        with np.errstate(over="ignore"):  # a^(eps/2-1) -> inf only as a -> 0, where f = inf
            out[small] = _inner_scaled(asm, es) + asm ** (0.5 * es - 1.0) * j1
    return out


def _check_eps(eps, upper=None):
    e = finite(eps, "eps")
    if np.any(e <= 0):
        raise ValueError(f"eps must be > 0 (eps = tau_v / collision time, eq. 5.15), got {eps!r}")
    if upper is not None and np.any(e >= upper):
        raise ValueError(f"eps must be < {upper} for this asymptotic form (see docs/theory.md), got {eps!r}")
    return e


def collision_frequency(number_density, d, T_xx):
    """Collision frequency 2 n d^2 sqrt(pi T_xx) of a particle in the streamwise gas (5.1).

    The rate n d^2 int dk (w.k)_+ of eq. (5.13) with the relative velocity w = w_x e_x,
    w_x Gaussian of variance 2 T_xx: n pi d^2 <abs(w_x)> = 2 n d^2 sqrt(pi T_xx), n the number
    density.

    Parameters
    ----------
    number_density : float or array
        Particles per unit volume (per wall unit cubed), > 0; never a particle count: a value
        whose volume fraction number_density pi d^3 / 6 exceeds 0.74 (the densest packing of
        spheres) is refused.
    d : float or array
        Particle diameter (wall units), > 0.
    T_xx : float or array
        Streamwise mean square velocity, > 0.

    Returns
    -------
    nu : array, per unit (wall) time.

    Examples
    --------
    >>> round(float(collision_frequency(0.1, 1.0, 100.0 / np.pi)), 12)  # 2 n d^2 sqrt(pi T)
    2.0
    """
    d = positive(d, "d")
    n = number_density_of_spheres(number_density, d)
    T = positive(T_xx, "T_xx")
    return 2.0 * n * d ** 2 * np.sqrt(np.pi * T)


def collision_parameter(tau_v, number_density, d, T_xx):
    """eps = 2 tau_v n d^2 sqrt(pi T_xx) of eq. (5.15): tau_v over the mean time between collisions.

    Parameters
    ----------
    tau_v : float or array
        Viscous relaxation time, > 0.
    number_density : float or array
        Particles per unit volume, > 0 (N / (lx ly lz), not N: see :func:`collision_frequency`).
    d, T_xx : float or array
        Diameter and streamwise mean square velocity (wall units), > 0.

    Returns
    -------
    eps : array (broadcast of the inputs)

    Notes
    -----
    The printed definition under eq. (5.15) is kept. It equals tau_v times
    :func:`collision_frequency`, which is what makes the loss rate N_out / f = eps / tau_v
    consistent with the mass balance of eq. (5.2) (printed eq. 5.14 lacks this factor 2).
    With n = 6 phi / (pi d^3), eps = (12 / sqrt(pi)) phi tau_v sqrt(T_xx) / d, i.e.
    (12 / sqrt(pi)) / T_xx times the last column of Table 3.

    Examples
    --------
    >>> round(float(collision_parameter(223.2, 6.905e-5, 1.377, 4.30)), 4)  # run 1
    0.2148
    """
    return positive(tau_v, "tau_v") * collision_frequency(number_density, d, T_xx)


def radial_influx(v_r, T_xx, eps, tau_v):
    """Collisional flux into v_r, N_in of eqs. (5.2), (5.12), per particle (f normalised to 1).

    N_in = eps / (2 pi T_xx tau_v) exp(-v_r^2 / 2T_xx) K0(v_r^2 / 2T_xx): derived from the
    collision kinematics (5.3)-(5.10); the printed eq. (5.12) has K0(v_r^2/T_xx), a factor
    1/2 and n^2 (docs/theory.md).

    Examples
    --------
    >>> from scipy.integrate import quad
    >>> rate = quad(lambda v: 2 * np.pi * v * radial_influx(v, 1.0, 0.1, 2.0), 0, np.inf)[0]
    >>> round(rate, 10)  # eps / tau_v
    0.05
    """
    v = nonnegative(v_r, "v_r")
    T = positive(T_xx, "T_xx")
    e = positive(eps, "eps")
    tau = positive(tau_v, "tau_v")
    return e / (2.0 * np.pi * T * tau) * _collision_kernel(v, T)


def radial_loss_rate(eps, tau_v):
    """N_out / f: the collision frequency eps / tau_v of a slow particle (eqs. 5.14-5.15, corrected)."""
    return positive(eps, "eps") / positive(tau_v, "tau_v")


def radial_outflux(v_r, T_xx, eps, tau_v):
    """Collisional flux out of v_r, N_out = (eps / tau_v) f(v_r) of eq. (5.14) (corrected by 2).

    Examples
    --------
    >>> round(float(radial_outflux(1.0, 1.0, 0.1, 2.0) / radial_pdf(1.0, 1.0, 0.1)), 12)
    0.05
    """
    return radial_loss_rate(eps, tau_v) * radial_pdf(v_r, T_xx, eps)


def radial_pdf(v_r, T_xx, eps):
    """Radial velocity density f(v_r) of eq. (5.16), normalised as eq. (5.17).

    f(v_r) = eps / (2 pi T_xx) v_r^(eps - 2) int_{v_r}^inf s^(1 - eps) exp(-s^2/2T_xx) K0(s^2/2T_xx) ds,

    the solution of the second line of eq. (5.15) that decays at infinity; it satisfies
    2 pi int_0^inf v_r f dv_r = 1.

    Parameters
    ----------
    v_r : float or array
        Radial (cross-stream) speeds, >= 0. f(0) = inf (the density is singular at 0).
    T_xx : float or array
        Streamwise mean square velocity of eq. (5.1), > 0.
    eps : float or array
        Collision parameter of eq. (5.15), 0 < eps <= 50 (the analysis assumes eps << 1).

    Returns
    -------
    f : array, the broadcast shape of the inputs; units 1 / velocity^2.

    Notes
    -----
    Evaluated as eps / (4 pi T_xx) a^(eps/2 - 1) J(a), a = v_r^2 / 2T_xx (module notes);
    relative accuracy ~1e-14 for v_r / sqrt(T_xx) in [1e-6, 10] and eps <= 30 (2e-12 at eps = 50). For large
    v_r the value underflows to 0 gracefully (no NaN).

    Examples
    --------
    >>> from scipy.integrate import quad
    >>> mass = quad(lambda v: 2 * np.pi * v * radial_pdf(v, 2.0, 0.3), 0, np.inf, limit=200)[0]
    >>> round(mass, 8)
    1.0
    """
    v = nonnegative(v_r, "v_r")
    T = positive(T_xx, "T_xx")
    e = _check_eps(eps)
    if np.any(e > EPS_MAX):
        raise ValueError(f"eps must be <= {EPS_MAX} for radial_pdf (the analysis assumes eps << 1; the "
                         f"quadrature is verified up to {EPS_MAX}), got {eps!r}")
    v, T, e = np.broadcast_arrays(v, T, e)
    shape = v.shape
    with np.errstate(over="ignore"):
        a = np.minimum(0.5 * (v / np.sqrt(T)) ** 2, 1e300).ravel()  # f underflows to 0 long before
    T = T.ravel()
    e = e.ravel()
    out = np.full(a.shape, np.inf)
    pos = np.flatnonzero(a > 0)
    for start in range(0, pos.size, _CHUNK):
        idx = pos[start:start + _CHUNK]
        out[idx] = e[idx] / (4.0 * np.pi * T[idx]) * _scaled_pdf(a[idx], e[idx])
    return out.reshape(shape)


def radial_mean_square(T_xx, eps):
    """<v_r^2> = 2 pi int v_r^3 f dv_r = 2 T_xx eps / (3 (2 + eps)) of the density :func:`radial_pdf`.

    Notes
    -----
    The printed eq. (5.18) reads 4 T_xx eps / (3 (2 + eps)), twice this. The form here follows
    from (5.16) by exchanging the order of integration and int_0^inf x e^-x K0(x) dx = 1/3, and
    equally from the energy balance of (5.2): 2 <v_r^2> / tau_v = (eps / tau_v) (2 T_xx / 3 -
    <v_r^2>), 2 T_xx / 3 being the mean square radial speed a collision produces.

    Examples
    --------
    >>> float(radial_mean_square(3.0, 1.0))
    0.6666666666666666
    """
    T = positive(T_xx, "T_xx")
    e = _check_eps(eps)
    return 2.0 * T * e / (3.0 * (2.0 + e))


def radial_mean_square_forced(T_xx, eps, tau_Dyy, tau_Dzz):
    """<v_r^2> of fig. 23: the collisional part :func:`radial_mean_square` plus tau_v (D_yy + D_zz).

    Section 5 derives (5.16) with no cross-stream forcing; fig. 23 compares the simulations with
    the superposition of the two sources of cross-stream fluctuations, collisions (eq. 5.18,
    corrected) and the fluctuating force (eq. 2.8, T_yy + T_zz = tau_v (D_yy + D_zz)).

    Parameters
    ----------
    T_xx : float or array
        Streamwise mean square velocity (> 0).
    eps : float or array
        Collision parameter of eq. (5.15) (:func:`collision_parameter`).
    tau_Dyy, tau_Dzz : float or array
        tau_v D_yy and tau_v D_zz (>= 0).

    Notes
    -----
    The superposition holds to first order in eps: when the force and the collisions act
    together, drag and collisions both remove the forced part, which becomes
    tau_v (D_yy + D_zz) 2 / (2 + eps) (the renewal model of tests/theory/test_radial.py).

    Examples
    --------
    >>> float(radial_mean_square_forced(3.0, 1.0, 0.1, 0.2))
    0.9666666666666666
    """
    tyy = nonnegative(tau_Dyy, "tau_Dyy")
    tzz = nonnegative(tau_Dzz, "tau_Dzz")
    return radial_mean_square(T_xx, eps) + tyy + tzz


def radial_mean_square_small_eps(T_xx, eps):
    """Leading small-eps form of :func:`radial_mean_square`: <v_r^2> ~ T_xx eps / 3 (eq. 5.19, corrected).

    In terms of the particle parameters, T_xx eps / 3 = (2 sqrt(pi) / 3) tau_v n d^2 T_xx^(3/2).
    The printed eq. (5.19) reads 2 T_xx eps / 3, the limit of the printed (5.18); both are twice
    the limit of the distribution (5.16) (docs/theory.md).

    Examples
    --------
    >>> float(radial_mean_square_small_eps(3.0, 0.01))
    0.01
    """
    T = positive(T_xx, "T_xx")
    e = _check_eps(eps)
    return T * e / 3.0


def _gammaln1p(s):
    """log Gamma(1 + s), accurate also for tiny |s| (where 1 + s would round)."""
    from scipy.special import gammaln, zeta
    s = np.asarray(s, dtype=float)
    out = gammaln(1.0 + s)
    small = np.abs(s) < 0.2
    if np.any(small):
        ss = s[small]
        acc = -_EULER_GAMMA * ss  # log Gamma(1 + s) = -gamma s + sum_k zeta(k) (-s)^k / k
        for k in range(2, 40):
            acc = acc + zeta(k) * (-ss) ** k / k
        out[small] = acc
    return out


def _upper_gamma(s, z):
    """Upper incomplete gamma Gamma(s, z) for -1 < s < 1, z > 0 (1-D arrays of equal shape).

    z < 1.5: Gamma(s, z) = (Gamma(1+s) - 1)/s - (z^s - 1)/s - z^s sum_{k>=1} (-z)^k / (k! (s+k)),
    written so that s -> 0 is smooth (limit -gamma - log z - ...); z >= 1.5: the Legendre
    continued fraction (modified Lentz), which converges for z > s + 1.
    """
    s, z = np.broadcast_arrays(np.asarray(s, dtype=float), np.asarray(z, dtype=float))
    s, z = s.ravel(), z.ravel()
    out = np.empty(s.shape)
    lo = z < 1.5
    if np.any(lo):
        sl, zl = s[lo], z[lo]
        nz = sl != 0
        g1 = np.full(sl.shape, -_EULER_GAMMA)
        zs = np.log(zl)
        g1[nz] = np.expm1(_gammaln1p(sl[nz])) / sl[nz]
        zs[nz] = np.expm1(sl[nz] * np.log(zl[nz])) / sl[nz]
        series = np.zeros_like(zl)
        term = np.ones_like(zl)
        for k in range(1, 60):
            term = term * (-zl) / k
            series = series + term / (sl + k)
        out[lo] = g1 - zs - zl ** sl * series
    hi = ~lo
    if np.any(hi):
        sh, zh = s[hi], z[hi]
        tiny = 1e-300
        b = zh + 1.0 - sh
        c = np.full_like(zh, 1.0 / tiny)
        dd = 1.0 / b
        h = dd.copy()
        for i in range(1, 300):
            an = -i * (i - sh)
            b = b + 2.0
            dd = an * dd + b
            dd = np.where(np.abs(dd) < tiny, tiny, dd)
            c = b + an / c
            c = np.where(np.abs(c) < tiny, tiny, c)
            dd = 1.0 / dd
            h = h * dd * c
        out[hi] = np.exp(-zh + sh * np.log(zh)) * h
    return out


def radial_pdf_large_v(v_r, T_xx, eps):
    """Large-v_r asymptote (5.20): f ~ eps T_xx^(-eps/2) / (4 sqrt(pi)) Gamma((1-eps)/2, v_r^2/T_xx) / v_r^(2-eps).

    Obtained from (5.16) with K0(x) ~ sqrt(pi / 2x) e^-x; the printed (5.20) gives the same
    function of v_r without the constant. Relative error ~ T_xx / (4 v_r^2) (the next term
    of the Bessel expansion), so it is useful for v_r >~ 3 sqrt(T_xx). Requires 0 < eps < 2.

    Examples
    --------
    >>> float(radial_pdf_large_v(8.0, 1.0, 0.2) / radial_pdf(8.0, 1.0, 0.2))  # doctest: +ELLIPSIS
    1.00...
    """
    v = positive(v_r, "v_r")
    T = positive(T_xx, "T_xx")
    e = _check_eps(eps, upper=2.0)
    v, T, e = np.broadcast_arrays(v, T, e)
    g = _upper_gamma(0.5 * (1.0 - e), v ** 2 / T).reshape(v.shape)
    return e * T ** (-0.5 * e) / (4.0 * np.sqrt(np.pi)) * g * v ** (e - 2.0)


def radial_pdf_small_v(v_r, T_xx, eps):
    """Small-v_r asymptote of (5.16) for 0 < eps < 2 (corrects the printed eq. 5.21).

    f ~ C v_r^(eps - 2) + eps / (2 pi T_xx (2 - eps)) [log(v_r^2 / 4T_xx) + gamma - 2 / (2 - eps)],

    C = eps Gamma(mu)^2 / (4 sqrt(pi) Gamma(mu + 1/2)) T_xx^(-eps/2), mu = 1 - eps/2, gamma the
    Euler constant. The printed (5.21), f ~ log(v_r^2/T_xx) / (2 - eps), is the particular
    solution only; the power term (the homogeneous solution, fixed by the decay at infinity)
    dominates as v_r -> 0. Absolute error O(v_r^2 log v_r / T_xx^2).

    Examples
    --------
    >>> round(float(radial_pdf_small_v(1e-3, 1.0, 0.2) / radial_pdf(1e-3, 1.0, 0.2)), 9)
    1.0
    """
    from scipy.special import gammaln
    v = positive(v_r, "v_r")
    T = positive(T_xx, "T_xx")
    e = _check_eps(eps, upper=2.0)
    mu = 1.0 - 0.5 * e
    C = e * np.exp(2.0 * gammaln(mu) - gammaln(mu + 0.5)) / (4.0 * np.sqrt(np.pi)) * T ** (-0.5 * e)
    log_part = e / (2.0 * np.pi * T * (2.0 - e)) * (np.log(v ** 2 / (4.0 * T)) + _EULER_GAMMA - 2.0 / (2.0 - e))
    return C * v ** (e - 2.0) + log_part


def radial_gaussian_pdf(v_r, mean_square):
    """The 2-D isotropic Gaussian in (v_y, v_z) with <v_r^2> = mean_square: exp(-v_r^2/m) / (pi m).

    The reference curve of fig. 24 (the Gaussian of the same mean square radial velocity),
    normalised with the same measure 2 pi v_r dv_r as :func:`radial_pdf`.

    Examples
    --------
    >>> round(float(radial_gaussian_pdf(0.0, 1.0 / np.pi)), 12)
    1.0
    """
    v = nonnegative(v_r, "v_r")
    m = positive(mean_square, "mean_square")
    return np.exp(-v ** 2 / m) / (np.pi * m)
