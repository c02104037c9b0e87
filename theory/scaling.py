"""Section 5.1 scaling estimates (Tables 2-3), the fitted law of fig. 22, the F factor of eq. (4.1),
and the printed tables themselves (ffs/theory/data/, copies of Tables 1-4).

Wall units throughout. gamma (the particle-phase mean shear rate at the channel centre) is
St_gamma / tau_v; phi is the solid volume fraction and d the particle diameter.
"""
from importlib import resources
from itertools import product

import numpy as np

from .validation import finite, nonnegative, positive

_TABLES = {
    "table1": "table1_runs.csv",
    "table2": "table2_streamwise_sources.csv",
    "table3": "table3_crossstream_sources.csv",
    "table4": "table4_centre_temperature.csv",
}


def _table_file(name):
    key = str(name).removesuffix(".csv")
    for short, fname in _TABLES.items():
        if key in (short, fname.removesuffix(".csv")):
            return fname
    raise ValueError(f"name must be one of {sorted(_TABLES)} (or their file stems), got {name!r}")


def _read(name):
    text = (resources.files(__package__) / "data" / _table_file(name)).read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    header = lines[0].split(",")
    cells = [ln.split(",") for ln in lines[1:]]
    comments = [ln[1:].strip() for ln in text.splitlines() if ln.startswith("#")]
    return header, cells, comments


def _half_unit(cell):
    """Half a unit of the last printed digit of a number written as in the tables (nan if blank)."""
    cell = cell.strip()
    if not cell:
        return np.nan
    mant, _, exp = cell.lower().partition("e")
    decimals = len(mant.partition(".")[2])
    return 0.5 * 10.0 ** (-decimals) * 10.0 ** (int(exp) if exp else 0)


def _column(values):
    try:
        return np.array([float(v) if v.strip() else np.nan for v in values])
    except ValueError:
        return np.array(values)


def load_table(name):
    """One of the paper's Tables 1-4 as a dict ``column -> array`` (copies in ffs/theory/data/).

    Parameters
    ----------
    name : {"table1", "table2", "table3", "table4"} or the file stem (e.g. "table1_runs")

    Returns
    -------
    dict of read-only arrays: numeric columns as float (a blank printed cell is NaN: run 5 of
    Table 1 has no printed collision times or St), text columns as str.

    Examples
    --------
    >>> t = load_table("table1")
    >>> float(t["tau_v"][0]), str(t["regime"][-1])
    (223.2, 'c')
    """
    header, cells, _ = _read(name)
    out = {}
    for j, col in enumerate(header):
        a = _column([row[j] for row in cells])
        a.setflags(write=False)
        out[col] = a
    return out


def table_rounding(name):
    """Half a unit of the last printed digit of every numeric entry of a table (dict like load_table).

    A printed 0.12 gives 0.005, 3.85e-3 gives 0.005e-3, 8000 gives 0.5. Used to test derived
    columns "to the printed rounding".
    """
    header, cells, _ = _read(name)
    out = {}
    for j, col in enumerate(header):
        if _column([row[j] for row in cells]).dtype.kind != "f":
            continue
        a = np.array([_half_unit(row[j]) for row in cells])
        a.setflags(write=False)
        out[col] = a
    return out


def table_comments(name):
    """The comment lines (source citation) at the top of a table file."""
    return _read(name)[2]


def _shear(St_gamma, tau_v):
    return finite(St_gamma, "St_gamma") / positive(tau_v, "tau_v")


def streamwise_sources(d, phi, tau_v, St_gamma, tau_Dxx, tau_Dyy):
    """The three estimates of the streamwise mean square velocity of section 5.1 (Table 2).

    (a) tau_v D_xx, the input ``tau_Dxx`` itself; (b) tau_v D_yy St_gamma^2 (cross-stream
    transport across the mean shear); (c) phi (gamma d)^2 St_gamma^3 (collisions between
    particles on neighbouring streamlines), with gamma = St_gamma / tau_v.

    Parameters
    ----------
    d, phi, tau_v : float or array
        Diameter, volume fraction, relaxation time (> 0).
    St_gamma : float or array
        tau_v times the particle mean shear rate (finite).
    tau_Dxx, tau_Dyy : float or array
        tau_v D_xx and tau_v D_yy (>= 0).

    Returns
    -------
    dict of arrays (broadcast): "tau_Dxx", "tau_Dyy_St_gamma_sq", "gamma_d_sq",
    "phi_gamma_d_sq_St_gamma_cubed" (the derived column names of Table 2), and "shear_rate".

    Examples
    --------
    >>> s = streamwise_sources(1.377, 9.44e-5, 223.2, 10.06, 0.85, 0.12)  # Table 2, run 1
    >>> round(float(s["gamma_d_sq"]), 5), round(float(s["phi_gamma_d_sq_St_gamma_cubed"]), 6)
    (0.00385, 0.00037)
    """
    d = positive(d, "d")
    phi = positive(phi, "phi")
    g = _shear(St_gamma, tau_v)
    St = finite(St_gamma, "St_gamma")
    txx = nonnegative(tau_Dxx, "tau_Dxx")
    tyy = nonnegative(tau_Dyy, "tau_Dyy")
    gd2 = (g * d) ** 2
    out = {
        "tau_Dxx": txx * np.ones_like(gd2),
        "tau_Dyy_St_gamma_sq": tyy * St ** 2,
        "gamma_d_sq": gd2,
        "phi_gamma_d_sq_St_gamma_cubed": phi * gd2 * St ** 3,
        "shear_rate": g * np.ones_like(d),
    }
    return {k: np.broadcast_to(v, np.broadcast_shapes(*(a.shape for a in out.values()))).copy()
            for k, v in out.items()}


def crossstream_sources(d, phi, tau_v, St_gamma, tau_Dyy, T_xx):
    """The three estimates of the cross-stream mean square velocity of section 5.1 (Table 3).

    (a) tau_v D_yy, the input; (b) phi (gamma d)^2 St_gamma (shear-induced collisions,
    Tsao & Koch 1995); (c) phi (T_xx^(1/2) tau_v / d) T_xx (collisions driven by the
    streamwise fluctuations), gamma = St_gamma / tau_v.

    Returns
    -------
    dict of arrays (broadcast): "tau_Dyy", "gamma_d_sq", "phi_gamma_d_sq_St_gamma",
    "phi_sqrtTxx_tau_over_d_Txx" (the derived column names of Table 3), and two more:
    "eps", the collision parameter of eq. (5.15) with n = 6 phi / (pi d^3), i.e.
    (12 / sqrt(pi)) phi tau_v sqrt(T_xx) / d, and "radial_mean_square", <v_r^2> of the
    distribution (5.16) for that eps, 2 T_xx eps / (3 (2 + eps)) (eq. 5.18 corrected).

    Examples
    --------
    >>> s = crossstream_sources(1.377, 9.44e-5, 223.2, 10.06, 0.12, 4.30)  # Table 3, run 1
    >>> round(float(s["phi_sqrtTxx_tau_over_d_Txx"]), 3), round(float(s["eps"]), 4)
    (0.136, 0.2148)
    """
    d = positive(d, "d")
    phi = positive(phi, "phi")
    tau = positive(tau_v, "tau_v")
    g = _shear(St_gamma, tau_v)
    St = finite(St_gamma, "St_gamma")
    tyy = nonnegative(tau_Dyy, "tau_Dyy")
    T = positive(T_xx, "T_xx")
    gd2 = (g * d) ** 2
    eps = 12.0 / np.sqrt(np.pi) * phi * tau * np.sqrt(T) / d
    out = {
        "tau_Dyy": tyy * np.ones_like(gd2),
        "gamma_d_sq": gd2,
        "phi_gamma_d_sq_St_gamma": phi * gd2 * St,
        "phi_sqrtTxx_tau_over_d_Txx": phi * np.sqrt(T) * tau / d * T,
        "eps": eps,
        "radial_mean_square": 2.0 * T * eps / (3.0 * (2.0 + eps)),
    }
    shape = np.broadcast_shapes(*(a.shape for a in out.values()))
    return {k: np.broadcast_to(v, shape).copy() for k, v in out.items()}


def fig22_streamwise_temperature(tau_Dxx, tau_Dyy, St_gamma):
    """The fitted law of fig. 22: T_xx = tau_v D_xx + tau_v D_yy (14 + 0.12 St_gamma^2).

    A fit to fluctuating-force simulations at the channel centre (phi = 9.44e-5, high St_gamma),
    not a derivation. Compare :func:`ffs.theory.shear_temperature`, whose collisionless homogeneous
    form is T_xx = tau_v D_xx - St_gamma tau_v D_xy + (St_gamma^2 / 2) tau_v D_yy (docs/theory.md).

    Examples
    --------
    >>> float(fig22_streamwise_temperature(0.85, 0.12, 10.0))
    3.97
    """
    txx = nonnegative(tau_Dxx, "tau_Dxx")
    tyy = nonnegative(tau_Dyy, "tau_Dyy")
    St = finite(St_gamma, "St_gamma")
    return txx + tyy * (14.0 + 0.12 * St ** 2)


def _trapezoid(f, y, axis):
    return np.trapezoid(f, y, axis=axis)


def f_factor(y, m2_turbulent, m2_laminar, axis=-1):
    """The factor F of eq. (4.1): the relative change of a second-moment profile made by turbulence.

    F = [ int (<v'_t^2> - <v'_0^2>)^2 dy / int <v'_t^2>^2 dy ]^(1/2), by the trapezoidal rule on
    the nodes ``y`` (the paper integrates over the channel, y from 0 to 2 delta).

    Parameters
    ----------
    y : (m,) array
        Strictly increasing wall-normal positions.
    m2_turbulent, m2_laminar : arrays with a length-m axis ``axis``
        <v'_i^2>(y) with and without the fluctuating force (e.g. shape (3, m) for the three
        components); they broadcast against each other.
    axis : int
        The axis of y in the profiles.

    Returns
    -------
    F : array, the profiles' shape without ``axis``.

    Notes
    -----
    The printed denominator reads <v_{i_t}^2> without the prime. It is read here as the same
    fluctuating moment <v'_{i_t}^2> as in the numerator: the text calls F the percentage change
    of the mean square velocities, and a total second moment (with the mean velocity, up to
    14.2^2 streamwise) would make F of order 1e-3 instead of the 0.1-0.8 of figs. 19-20.

    Examples
    --------
    >>> float(f_factor([0.0, 1.0, 2.0], [2.0, 2.0, 2.0], [1.5, 1.5, 1.5]))  # (2 - 1.5) / 2
    0.25
    """
    y = finite(y, "y")
    if y.ndim != 1 or y.size < 2:
        raise ValueError(f"y must be a 1-D array of at least 2 positions, got shape {y.shape}")
    if np.any(np.diff(y) <= 0):
        raise ValueError("y must be strictly increasing")
    mt = nonnegative(m2_turbulent, "m2_turbulent")
    m0 = nonnegative(m2_laminar, "m2_laminar")
    for name, a in (("m2_turbulent", mt), ("m2_laminar", m0)):
        if a.ndim == 0 or a.shape[axis] != y.size:
            raise ValueError(f"{name} must have length {y.size} along axis {axis}, got shape {a.shape}")
    mt, m0 = np.broadcast_arrays(mt, m0)
    den = _trapezoid(mt ** 2, y, axis)
    if np.any(den <= 0):
        raise ValueError("m2_turbulent must not vanish everywhere (the denominator of eq. 4.1 is 0)")
    return np.sqrt(_trapezoid((mt - m0) ** 2, y, axis) / den)


def rounding_interval(fun, inputs, half_units):
    """Range of ``fun(**inputs)`` when every input moves by up to its printed rounding.

    ``fun`` must be monotonic in each input over the box (true of the power laws of Tables 2-3);
    the extremes are then at its corners, all 2^k of which are evaluated. Returns (low, high),
    arrays broadcast like ``fun``'s output.

    Examples
    --------
    >>> lo, hi = rounding_interval(lambda a, b: a * b, {"a": 2.0, "b": 3.0}, {"a": 0.5, "b": 0.5})
    >>> float(lo), float(hi)
    (3.75, 8.75)
    """
    names = list(inputs)
    vals = [np.asarray(inputs[k], dtype=float) for k in names]
    dv = [np.asarray(half_units.get(k, 0.0), dtype=float) for k in names]
    lo = hi = None
    for signs in product((-1.0, 1.0), repeat=len(names)):
        r = np.asarray(fun(**{k: v + s * h for k, v, h, s in zip(names, vals, dv, signs)}), dtype=float)
        lo = r if lo is None else np.minimum(lo, r)
        hi = r if hi is None else np.maximum(hi, r)
    return lo, hi
