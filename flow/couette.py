"""The embedded turbulent plane Couette flow: mean velocity and D_ij(y) of eq. (3.1).

The paper's flow (section 4): walls at y = 0 and y = LY = 2 DELTA moving at -WALL_SPEED and
+WALL_SPEED, Re = 750 on the half-gap and half the wall-velocity difference, Re_tau = DELTA =
52.7, box 10 pi DELTA x 2 DELTA x 4 pi DELTA. Its DNS profiles are not published as numbers,
so this module builds a documented *model* of them (docs/flow.md says what is measured, what
is modelled and from which sources):

* Mean velocity from an eddy-viscosity closure of the total-stress balance of Couette flow,
  ``dU/dy - <u'v'> = 1`` (wall units, constant across the gap because there is no pressure
  gradient), with ``-<u'v'> = nu_t dU/dy``. Hence ``dU/dy = 1/(1 + nu_t)`` and
  ``<u'v'> = -nu_t/(1 + nu_t)``, so the balance holds identically. ``nu_t`` is Reichardt's
  wall-layer eddy viscosity ``kappa (eta - y_n tanh(eta/y_n))`` (``~ y^3`` at the wall, so
  ``<u'v'> ~ y^3``), written in the symmetric wall distance ``eta = y (LY - y)/LY`` and
  amplified in the core by ``(1 + B eta/eta_c)``; ``B`` is solved for so that
  ``U(0) = -WALL_SPEED`` and ``U(LY) = +WALL_SPEED`` (``U`` is odd about the centre).
* Normal Reynolds stresses with DNS-like shapes (near-wall peak of u_rms ~ 2.6 at y+ ~ 15,
  v_rms and w_rms rising monotonically into a core plateau; Bech et al. 1995, Komminaho et
  al. 1996; shapes only, magnitudes at the centre as stated in docs/flow.md) and the no-slip
  asymptotics ``u'u' ~ y^2``, ``v'v' ~ y^4``, ``w'w' ~ y^2``.
* Eulerian integral times ``Theta_ij(y)`` (eq. 3.1): a centre value per component, shortened
  towards the walls by sweeping of the structures past the fixed point by the mean flow,
  ``Theta_ii = Theta_ii_c / sqrt(1 + (U/sweep_ii)^2)``; ``Theta_xy = c_xy sqrt(Theta_xx
  Theta_yy)`` with a constant ``c_xy``, which keeps D positive semi-definite where
  ``|rho_uv| c_xy <= 1`` (checked).
* ``K_ij(y) = <u'_i u'_j>(y) Theta_ij(y)`` (tau_v-independent) and ``D_ij = K_ij / tau_v^2``
  (eq. 3.1). The centre values are calibrated to those implied by the paper's Tables 1, 2 and
  4: tau_v^2 D_xx = 190, tau_v^2 D_yy = 27, tau_v^2 D_xy = -47.3, tau_v^2 trace(D)/3 = 83.5
  and tau_f = Theta_xx(centre) = 54.

Wall units throughout (length nu/u*, time nu/u*^2, velocity u*). Index x = streamwise,
y = wall-normal, z = spanwise.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np

from ffs.theory import RE_TAU, paper_box

__all__ = [
    "DELTA", "LY", "LX", "LZ", "WALL_SPEED", "RE_BULK", "RE_TAU",
    "CouetteModel", "DEFAULT_MODEL", "couette_profile", "chebyshev_grid",
]

DELTA = RE_TAU                  #: channel half-width = Re_tau = 52.7 (section 4)
#: The paper's box (section 4): streamwise 10 pi delta, wall-normal gap 2 delta, spanwise 4 pi delta.
LX, LY, LZ = paper_box(DELTA)
WALL_SPEED = 14.2               #: walls move at -/+ 14.2 u* (section 4, Table 1 caption)
RE_BULK = 750.0                 #: Re on the half-gap and half the wall-velocity difference
RE_TAU = DELTA

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
_GL_X = 0.5 * (_GL_X + 1.0)      # nodes on [0, 1]
_GL_W = 0.5 * _GL_W


@dataclass(frozen=True, slots=True)
class CouetteModel:
    """Parameters of the modelled Couette profiles (defaults: the paper's flow).

    Parameters
    ----------
    delta, wall_speed : float
        Half-gap (= Re_tau) and wall speed, wall units.
    kappa, y_n : float
        Reichardt's eddy viscosity ``kappa (eta - y_n tanh(eta / y_n))`` near each wall.
    K_xx_centre, K_yy_centre, K_zz_centre, K_xy_centre : float
        ``tau_v^2 D_ij`` at the channel centre (Tables 2 and 4).
    tau_f : float
        Streamwise Eulerian integral time at the centre (``tau_v / St`` of Table 1).
    v_rms_centre, w_rms_centre : float
        Centre wall-normal and spanwise rms velocities (magnitudes typical of low-Re Couette
        DNS; modelled). The centre u_rms follows from ``K_xx_centre / tau_f``.
    u_ell, u_bump_ell, u_bump : float
        ``u_rms = a (1 - exp(-eta/u_ell)) + u_bump (eta/l) exp((1 - (eta/l)^2)/2)``,
        ``l = u_bump_ell``; ``a`` is solved from the centre value.
    v_ell, w_ell : float
        ``v_rms ∝ x^2/(1 + x^2)``, ``x = eta/v_ell``; ``w_rms ∝ x/(1 + x)``, ``x = eta/w_ell``.
    sweep_xx, sweep_yy, sweep_zz : float
        Mean-flow speed at which the integral time is shortened by 1/sqrt(2) (sweeping model).
    """

    delta: float = DELTA
    wall_speed: float = WALL_SPEED
    kappa: float = 0.41
    y_n: float = 11.0
    K_xx_centre: float = 190.0
    K_yy_centre: float = 27.0
    K_zz_centre: float = 33.5
    K_xy_centre: float = -47.3
    tau_f: float = 54.0
    v_rms_centre: float = 0.85
    w_rms_centre: float = 1.05
    u_ell: float = 20.0
    u_bump_ell: float = 11.0
    u_bump: float = 1.67
    v_ell: float = 10.0
    w_ell: float = 5.0
    sweep_xx: float = 8.0
    sweep_yy: float = 3.5
    sweep_zz: float = 3.5

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise ValueError(f"CouetteModel.{name} must be a finite number, got {value!r}")
            if name == "K_xy_centre":
                if value >= 0:
                    raise ValueError(f"CouetteModel.K_xy_centre must be < 0 (mean shear dU/dy > 0 gives "
                                     f"<u'v'> < 0), got {value!r}")
            elif name == "u_bump":
                if value < 0:
                    raise ValueError(f"CouetteModel.u_bump must be >= 0, got {value!r}")
            elif value <= 0:
                raise ValueError(f"CouetteModel.{name} must be > 0, got {value!r}")
        if self.wall_speed >= self.delta:
            raise ValueError(f"CouetteModel.wall_speed must be < delta for a turbulent profile "
                             f"(laminar Couette flow has wall_speed = delta), got {self.wall_speed!r}")
        _calibration(self)   # raises ValueError for parameters that give no valid profile


# ---------------------------------------------------------------------------- shapes
def _eta(y, delta):
    """Symmetric wall distance y (2 delta - y) / (2 delta): ~ y at y = 0, ~ 2 delta - y at the top."""
    return y * (2.0 * delta - y) / (2.0 * delta)


def _nu_inner(eta, m):
    return m.kappa * (eta - m.y_n * np.tanh(eta / m.y_n))


def _nu_t(y, m, B):
    e = _eta(y, m.delta)
    return _nu_inner(e, m) * (1.0 + B * e / (0.5 * m.delta))


def _dU_dy(y, m, B):
    return 1.0 / (1.0 + _nu_t(y, m, B))


def _integral_from_centre(y, m, B, panels=16):
    """int_delta^y dU/dy dy' by composite 16-point Gauss-Legendre (round-off accurate)."""
    y = np.asarray(y, dtype=float)
    edges = np.linspace(0.0, 1.0, panels + 1)
    x = (edges[:-1, None] + (edges[1:] - edges[:-1])[:, None] * _GL_X[None, :]).ravel()
    w = np.repeat(np.diff(edges), _GL_X.size) * np.tile(_GL_W, panels)
    s = m.delta + (y[..., None] - m.delta) * x
    return (y - m.delta) * np.sum(w * _dU_dy(s, m, B), axis=-1)


def _bump(e, ell):
    r = e / ell
    return r * np.exp(0.5 * (1.0 - r * r))


def _v_shape(e, ell):
    x = (e / ell) ** 2
    return x / (1.0 + x)


def _w_shape(e, ell):
    x = e / ell
    return x / (1.0 + x)


def _bisect(f, lo, hi):
    """A root of f in [lo, hi], where f(lo) >= 0 >= f(hi), to the last bit of the float
    (about 50 halvings; NumPy only, so that a run need not import scipy.optimize)."""
    while True:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            return mid
        if f(mid) > 0:
            lo = mid
        else:
            hi = mid


@lru_cache(maxsize=16)
def _calibration(m):
    """Solve the closure constant B and the centre amplitudes; check positive semi-definiteness."""
    half = lambda B: -float(_integral_from_centre(0.0, m, B)) - m.wall_speed  # noqa: E731
    lo, hi = 0.0, 1.0
    if half(lo) < 0:
        raise ValueError(f"CouetteModel: Reichardt's eddy viscosity alone already gives U(delta) - U(0) = "
                         f"{half(lo) + m.wall_speed:.4g} < wall_speed = {m.wall_speed}; no core amplification "
                         f"B >= 0 fits (lower kappa or y_n larger)")
    while half(hi) > 0:
        hi *= 2.0
        if hi > 1e6:
            raise ValueError("CouetteModel: no core amplification B fits U(0) = -wall_speed")
    B = _bisect(half, lo, hi)
    e_c = 0.5 * m.delta
    nu_c = float(_nu_t(m.delta, m, B))
    uv_c = -nu_c / (1.0 + nu_c)
    u_c = math.sqrt(m.K_xx_centre / m.tau_f)
    a_u = (u_c - m.u_bump * _bump(e_c, m.u_bump_ell)) / (1.0 - math.exp(-e_c / m.u_ell))
    if a_u <= 0:
        raise ValueError(f"CouetteModel.u_bump = {m.u_bump} exceeds the centre u_rms {u_c:.4g} "
                         f"(K_xx_centre / tau_f); no positive core amplitude fits")
    theta_c = {
        "xx": m.tau_f,
        "yy": m.K_yy_centre / m.v_rms_centre ** 2,
        "zz": m.K_zz_centre / m.w_rms_centre ** 2,
        "xy": m.K_xy_centre / uv_c,
    }
    c_xy = theta_c["xy"] / math.sqrt(theta_c["xx"] * theta_c["yy"])
    cal = {"B": B, "a_u": a_u, "u_rms_centre": u_c, "uv_centre": uv_c, "theta_centre": theta_c, "c_xy": c_xy}
    # positive semi-definiteness, K_xy^2 <= K_xx K_yy  <=>  |rho_uv| c_xy <= 1, on a fine grid
    y = chebyshev_grid(m.delta, 2049)[1:1025]
    s = _stresses(y, m, cal)
    rho = s["uv"] / np.sqrt(s["uu"] * s["vv"])
    worst = int(np.argmax(np.abs(rho)))
    if abs(rho[worst]) * c_xy > 1.0:
        raise ValueError(f"CouetteModel: D is not positive semi-definite at y = {y[worst]:.4g}: "
                         f"|rho_uv| c_xy = {abs(rho[worst]) * c_xy:.4g} > 1 (c_xy = Theta_xy/sqrt(Theta_xx "
                         f"Theta_yy) = {c_xy:.4g}); change K_xy_centre, v_rms_centre or tau_f")
    return cal


def _stresses(y, m, cal):
    e = _eta(y, m.delta)
    e_c = 0.5 * m.delta
    u_rms = cal["a_u"] * (1.0 - np.exp(-e / m.u_ell)) + m.u_bump * _bump(e, m.u_bump_ell)
    v_rms = m.v_rms_centre * _v_shape(e, m.v_ell) / _v_shape(e_c, m.v_ell)
    w_rms = m.w_rms_centre * _w_shape(e, m.w_ell) / _w_shape(e_c, m.w_ell)
    nu = _nu_t(y, m, cal["B"])
    return {"uu": u_rms ** 2, "vv": v_rms ** 2, "ww": w_rms ** 2, "uv": -nu / (1.0 + nu), "nu_t": nu}


def chebyshev_grid(delta, n_points):
    """Gauss-Lobatto points ``delta (1 - cos(pi j / (n - 1)))`` on [0, 2 delta]: dense at both walls.

    Symmetric about the centre; for odd ``n_points`` the centre y = delta is a grid point.
    """
    j = np.arange(n_points)
    y = delta * (1.0 - np.cos(np.pi * j / (n_points - 1)))
    y[0], y[-1] = 0.0, 2.0 * delta
    if n_points % 2 == 1:
        y[n_points // 2] = delta
    # exact mirror symmetry y_{n-1-j} = 2 delta - y_j
    half = (n_points + 1) // 2
    y[n_points - half:] = 2.0 * delta - y[:half][::-1]
    return y


def couette_profile(tau_v, n_points=129, *, y=None, model=None):
    """The embedded Couette flow: mean velocity and velocity-space diffusion D_ij(y), eq. (3.1).

    Parameters
    ----------
    tau_v : float
        Particle viscous relaxation time (wall units); D_ij = K_ij / tau_v^2 (eq. 3.1).
    n_points : int, optional
        Number of Chebyshev-Gauss-Lobatto points on [0, LY] (dense near both walls; odd
        numbers put a point at the centre). Ignored when ``y`` is given. 129 is fine enough for
        cubic-spline interpolation (docs/flow.md gives the interpolation error).
    y : array_like, optional
        Evaluate at these wall-normal positions in [0, 2 delta] instead of the grid.
    model : CouetteModel, optional
        Model parameters; :data:`DEFAULT_MODEL` (the paper's flow) when omitted.

    Returns
    -------
    dict of str -> ndarray
        ``y``, ``U``, ``dU_dy``, ``D_xx``, ``D_yy``, ``D_zz``, ``D_xy``, ``D_xz`` (zeros),
        ``D_yz`` (zeros); the Reynolds stresses ``uu``, ``vv``, ``ww``, ``uv``; the eddy
        viscosity ``nu_t``; the integral times ``Theta_xx``, ``Theta_yy``, ``Theta_zz``,
        ``Theta_xy``; and the tau_v-independent ``K_ij = <u'_i u'_j> Theta_ij`` (``K_xx`` ...).

    Notes
    -----
    The total stress ``dU_dy - uv`` equals 1 to round-off at every y, ``U`` is odd and
    ``D`` even about the centre, and ``D_xy^2 <= D_xx D_yy`` everywhere (checked when the
    model is built). D_xz = D_yz = 0 by the spanwise reflection symmetry (section 2).

    Examples
    --------
    >>> p = couette_profile(223.2)
    >>> round(float(p["U"][0]), 6), round(float(p["U"][-1]), 6)
    (-14.2, 14.2)
    >>> round(float(p["K_xx"][64]), 6)      # tau_v^2 D_xx at the centre (Table 2)
    190.0
    """
    if not isinstance(tau_v, (int, float, np.floating, np.integer)) or isinstance(tau_v, bool):
        raise ValueError(f"tau_v must be a number, got {tau_v!r}")
    tau_v = float(tau_v)
    if not math.isfinite(tau_v) or tau_v <= 0:
        raise ValueError(f"tau_v must be finite and > 0, got {tau_v!r}")
    m = DEFAULT_MODEL if model is None else model
    if not isinstance(m, CouetteModel):
        raise ValueError(f"model must be a CouetteModel, got {type(m).__name__}")
    if y is None:
        if not isinstance(n_points, (int, np.integer)) or isinstance(n_points, bool) or n_points < 3:
            raise ValueError(f"n_points must be an integer >= 3, got {n_points!r}")
        yy = chebyshev_grid(m.delta, int(n_points))
    else:
        yy = np.array(y, dtype=float)
        if yy.ndim != 1 or yy.size == 0:
            raise ValueError(f"y must be a non-empty one-dimensional array, got shape {yy.shape}")
        if not np.all(np.isfinite(yy)):
            raise ValueError("y must be finite")
        if yy.min() < 0 or yy.max() > 2 * m.delta:
            raise ValueError(f"y must lie in [0, {2 * m.delta}], got values in [{yy.min()}, {yy.max()}]")
    cal = _calibration(m)
    s = _stresses(yy, m, cal)
    U = _integral_from_centre(yy, m, cal["B"])
    th = cal["theta_centre"]
    theta_xx = th["xx"] / np.sqrt(1.0 + (U / m.sweep_xx) ** 2)
    theta_yy = th["yy"] / np.sqrt(1.0 + (U / m.sweep_yy) ** 2)
    theta_zz = th["zz"] / np.sqrt(1.0 + (U / m.sweep_zz) ** 2)
    theta_xy = cal["c_xy"] * np.sqrt(theta_xx * theta_yy)
    K = {"xx": s["uu"] * theta_xx, "yy": s["vv"] * theta_yy, "zz": s["ww"] * theta_zz, "xy": s["uv"] * theta_xy}
    inv = (1.0 / tau_v) * (1.0 / tau_v)   # not 1 / tau_v**2, which underflows or overflows first
    if not 0.0 < inv < math.inf:
        raise ValueError(f"tau_v = {tau_v!r} gives D = K / tau_v^2 (eq. 3.1) outside the floating-point range")
    out = {
        "y": yy, "U": U, "dU_dy": _dU_dy(yy, m, cal["B"]),
        "D_xx": K["xx"] * inv, "D_yy": K["yy"] * inv, "D_zz": K["zz"] * inv, "D_xy": K["xy"] * inv,
        "D_xz": np.zeros_like(yy), "D_yz": np.zeros_like(yy),
        "uu": s["uu"], "vv": s["vv"], "ww": s["ww"], "uv": s["uv"], "nu_t": s["nu_t"],
        "Theta_xx": theta_xx, "Theta_yy": theta_yy, "Theta_zz": theta_zz, "Theta_xy": theta_xy,
    }
    out.update({f"K_{k}": v for k, v in K.items()})
    return out


DEFAULT_MODEL = CouetteModel()
