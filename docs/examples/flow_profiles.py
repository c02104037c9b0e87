"""
Profiles of the embedded Couette flow
=====================================

The model's profiles (ffs.flow.couette) and a round trip through ffs.flow.eulerian: synthetic signals built to carry the model's second moments and integral
times are turned back into D_ij(y) by diffusion_from_signals.

The module-level numbers (``profile``, ``centre``) are checked by tests/flow/test_couette.py; the
figures and the round trip run only under ``__main__``, with 4 signal ensembles of 2^15 samples
(16 of 2^17 with ``FFS_EXAMPLES_LONG=1``, which also writes docs/figures/flow_*.png).
"""
import os
import pathlib

import numpy as np

from ffs.flow.couette import DELTA, couette_profile

LONG = os.environ.get("FFS_EXAMPLES_LONG", "") == "1"
#: docs/figures (sphinx-gallery runs the examples in this folder, without __file__)
FIGURES = (pathlib.Path(__file__).resolve().parent if "__file__" in globals() else pathlib.Path.cwd()).parent / "figures"
TAU_V = 223.2                      # run 1 of Table 1; K_ij = tau_v^2 D_ij does not depend on it
profile = couette_profile(TAU_V)
c = profile["y"].size // 2
centre = {k: float(profile[k][c]) for k in ("U", "dU_dy", "uu", "vv", "ww", "uv", "Theta_xx", "Theta_yy",
                                             "Theta_zz", "Theta_xy", "K_xx", "K_yy", "K_zz", "K_xy")}
centre["trace_over_3"] = (centre["K_xx"] + centre["K_yy"] + centre["K_zz"]) / 3
centre["dU_dy_outer"] = centre["dU_dy"] * DELTA / profile["U"][-1]


def synthetic_signals(y, n_times, dt, rng):
    """Velocity signals (n_times, len(y), 3) whose covariance and integral times are the model's.

    Three independent unit AR(1) processes p, q, r per position, with times T_p = Theta_xy,
    T_q, T_r: u_x = a p + b q, u_y = c p + d r, u_z an AR(1) of its own. Then <u_x u_y> = a c
    and int R_xy = a c T_p, and a, b, c, d, T_q, T_r are solved so that uu, vv, K_xx, K_yy
    match too (a^2 taken in the middle of its feasible interval).
    """
    m = couette_profile(TAU_V, y=y)
    out = np.empty((n_times, len(y), 3))
    for iy in range(len(y)):
        uu, vv, uv = m["uu"][iy], m["vv"][iy], m["uv"][iy]
        Kxx, Kyy, Tp = m["K_xx"][iy], m["K_yy"][iy], m["Theta_xy"][iy]
        lo = uv ** 2 * Tp / Kyy
        hi = min(uu, Kxx / Tp)
        a2 = 0.5 * (lo + hi)
        a = np.sqrt(a2)
        cc = uv / a
        b2, d2 = uu - a2, vv - cc ** 2
        Tq, Tr = (Kxx - a2 * Tp) / b2, (Kyy - cc ** 2 * Tp) / d2
        p, q, r, s = (_ar1(n_times, T, dt, rng) for T in (Tp, Tq, Tr, m["Theta_zz"][iy]))
        out[:, iy, 0] = a * p + np.sqrt(b2) * q
        out[:, iy, 1] = cc * p + np.sqrt(d2) * r
        out[:, iy, 2] = np.sqrt(m["ww"][iy]) * s
    return out


def _ar1(n, T, dt, rng):
    from scipy.signal import lfilter

    phi = np.exp(-dt / T)
    x0 = rng.standard_normal()
    x, _ = lfilter([1.0], [1.0, -phi], np.sqrt(1 - phi ** 2) * rng.standard_normal(n), zi=[phi * x0])
    return x


def round_trip(y, n_ensembles=16, n_times=2 ** 17, dt=1.0, cutoff=600.0, seed=1):
    from ffs.flow.eulerian import diffusion_from_signals

    rng = np.random.default_rng(seed)
    ens = [synthetic_signals(y, n_times, dt, rng) for _ in range(n_ensembles)]
    return diffusion_from_signals(ens, dt, TAU_V, cutoff=cutoff)


# %%
# The profiles, and D_ij(y) recovered from synthetic signals by ``diffusion_from_signals``.

if __name__ == "__main__":
    import matplotlib.pyplot as plt

    save = (lambda fig, name: fig.savefig(FIGURES / name, dpi=120)) if LONG else (lambda fig, name: None)
    y = profile["y"]
    yd = y / DELTA
    for k, v in centre.items():
        print(f"centre {k:>13s} = {v:.6g}")

    fig, ax = plt.subplots(1, 2, figsize=(8, 3.4))
    ax[0].plot(yd, profile["U"], "k-")
    ax[0].set(xlabel=r"$y/\delta$", ylabel=r"$U^+$", title="mean velocity")
    ax[1].plot(yd, profile["dU_dy"], "k-", label=r"$dU^+/dy^+$")
    ax[1].plot(yd, -profile["uv"], "k--", label=r"$-\langle u'v'\rangle^+$")
    ax[1].plot(yd, profile["dU_dy"] - profile["uv"], "k:", label="total stress")
    ax[1].set(xlabel=r"$y/\delta$", title="stress balance")
    ax[1].legend(frameon=False)
    fig.tight_layout()
    save(fig, "flow_mean_velocity.png")

    fig, ax = plt.subplots(figsize=(5, 3.4))
    for k, ls, lab in (("uu", "-", r"$u'_{rms}$"), ("vv", "-.", r"$v'_{rms}$"), ("ww", "--", r"$w'_{rms}$")):
        ax.plot(yd, np.sqrt(profile[k]), "k" + ls, label=lab)
    ax.plot(yd, profile["uv"], "k:", label=r"$\langle u'v'\rangle$")
    ax.set(xlabel=r"$y/\delta$", ylabel="wall units", title="Reynolds stresses (model)")
    ax.legend(frameon=False, ncol=2)
    fig.tight_layout()
    save(fig, "flow_reynolds_stresses.png")

    fig, ax = plt.subplots(figsize=(5, 3.4))
    for k, ls in (("xx", "-"), ("yy", "-."), ("zz", "--"), ("xy", ":")):
        ax.plot(yd, profile[f"Theta_{k}"], "k" + ls, label=rf"$\Theta_{{{k}}}$")
    ax.set(xlabel=r"$y/\delta$", ylabel=r"$\Theta^+$", title="Eulerian integral times (model)")
    ax.legend(frameon=False)
    fig.tight_layout()
    save(fig, "flow_integral_times.png")

    yr = np.linspace(0.05, 1.0, 9) * DELTA
    rt = round_trip(yr) if LONG else round_trip(yr, n_ensembles=4, n_times=2 ** 15)
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for k, (i, j), ls, mk in (("xx", (0, 0), "-", "o"), ("yy", (1, 1), "-.", "s"), ("zz", (2, 2), "--", "^"),
                              ("xy", (0, 1), ":", "d")):
        ax.plot(yd, profile[f"K_{k}"], "k" + ls, label=rf"$\tau_v^2 D_{{{k}}}$")
        ax.errorbar(yr / DELTA, TAU_V ** 2 * rt.D[:, i, j], yerr=TAU_V ** 2 * 2 * rt.D_standard_error[:, i, j],
                    fmt=mk, color="C0", ms=4, mfc="none", capsize=2)
    ax.plot([], [], "o", color="C0", mfc="none", label="diffusion_from_signals\n(synthetic, $\\pm 2$ s.e.)")
    ax.set(xlabel=r"$y/\delta$", ylabel=r"$\tau_v^2 D_{ij}$", title="velocity-space diffusion (cf. fig. 2)")
    ax.legend(frameon=False, fontsize=8, ncol=2, loc="center", bbox_to_anchor=(0.62, 0.40))
    fig.tight_layout()
    save(fig, "flow_diffusion.png")
    model = couette_profile(TAU_V, y=yr)
    for k, (i, j) in (("xx", (0, 0)), ("yy", (1, 1)), ("zz", (2, 2)), ("xy", (0, 1))):
        z = (rt.D[:, i, j] - model[f"D_{k}"]) / rt.D_standard_error[:, i, j]
        print(f"round trip D_{k}: (recovered - model)/s.e. = {np.array2string(z, precision=2)}")
