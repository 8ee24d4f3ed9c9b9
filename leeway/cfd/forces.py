"""Forces on the body (paper §II-B.1): wall integration, time averages and Strouhal number.

Instantaneous coefficients C_D = F_x / (1/2 rho_inf c u_inf^2), C_L = F_y / (...) (paper's
equation; c the characteristic length).  The solver integrates the wall's pressure and
viscous stress as the momentum flux through the wall faces; :func:`wall_force` is that
integral for a given face pressure and stress, used directly by tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def wall_force(p_face, tau_face, normal_into_body, length):
    """Force on a body from face pressure (F,) and viscous stress (F, 2, 2), with unit normals
    pointing from the fluid into the body:  F = sum (p n - tau . n) L."""
    p_face = np.asarray(p_face)
    n = np.asarray(normal_into_body)
    traction = p_face[:, None] * n - np.einsum("fij,fj->fi", np.asarray(tau_face), n)
    return (traction * np.asarray(length)[:, None]).sum(axis=0)


def coefficients(force, rho_inf=1.0, u_inf=1.0, c=1.0):
    """(F_x, F_y) -> (C_D, C_L)."""
    q = 0.5 * rho_inf * u_inf ** 2 * c
    return force[..., 0] / q, force[..., 1] / q


@dataclass(frozen=True)
class ForceSummary:
    cd_mean: float
    cd_std: float
    cl_mean: float
    cl_std: float
    cl_amplitude: float
    strouhal: float
    window: tuple[float, float]


def strouhal_number(t, cl, min_amplitude: float = 1e-3) -> float:
    """Dominant frequency of the lift (St = f c / u_inf; 0 when the lift does not oscillate).

    The signal is resampled uniformly, detrended, Hann-windowed and zero-padded; the peak
    is refined by parabolic interpolation of the log spectrum."""
    t, cl = np.asarray(t, float), np.asarray(cl, float)
    if t.size < 16 or 0.5 * (cl.max() - cl.min()) < min_amplitude:
        return 0.0
    n = t.size
    tu = np.linspace(t[0], t[-1], n)
    x = np.interp(tu, t, cl)
    x = x - np.polyval(np.polyfit(tu, x, 1), tu)
    x = x * np.hanning(n)
    nfft = 8 * int(2 ** np.ceil(np.log2(n)))
    spec = np.abs(np.fft.rfft(x, nfft))
    freq = np.fft.rfftfreq(nfft, d=tu[1] - tu[0])
    k = int(np.argmax(spec[1:]) + 1)
    if 1 <= k < spec.size - 1:
        a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
        shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
        return float((k + shift) * (freq[1] - freq[0]))
    return float(freq[k])


def summarise(t, cd, cl, t_start: float, t_end: float | None = None) -> ForceSummary:
    """Time averages of C_D and C_L over [t_start, t_end] (paper: t/t* = 500-1000)."""
    t = np.asarray(t)
    t_end = float(t[-1]) if t_end is None else t_end
    sel = (t >= t_start) & (t <= t_end)
    if sel.sum() < 2:
        raise ValueError(f"averaging window [{t_start}, {t_end}] holds fewer than 2 samples "
                         f"(run ends at t/t* = {t[-1]:.2f})")
    tt, d, l_ = t[sel], np.asarray(cd)[sel], np.asarray(cl)[sel]
    w = np.gradient(tt)  # time weights: the step may vary
    mean = lambda x: float(np.sum(w * x) / np.sum(w))
    cdm, clm = mean(d), mean(l_)
    return ForceSummary(cdm, float(np.sqrt(mean((d - cdm) ** 2))), clm,
                        float(np.sqrt(mean((l_ - clm) ** 2))), float(0.5 * (l_.max() - l_.min())),
                        strouhal_number(tt, l_), (float(tt[0]), float(tt[-1])))
