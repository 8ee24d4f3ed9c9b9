"""Are the search areas right? Leeway ensembles on the lake hold-out, scored by how often the true
position falls inside their 50 % and 90 % containment areas, per lead (a reliability table).

Two ensembles, both of the leeway law of ``leeway forecast`` (current + downwind and crosswind
leeway linear in U10, :class:`leeway.leeway_table.LeewayCategory`), both strictly causal (the forcing
after the origin enters through a named forcing-forecast mode, ``hindcast`` or ``persistence``):

* ``leeway_fit`` -- the coefficients of the ``leeway_fit`` baseline (fitted per fold on the
  training windows of the held-out object's category, :func:`leeway.models.baselines.leeway_folds`) and a
  per-member leeway perturbation ``r sigma`` (``r ~ N(0, 1)`` per member, downwind and crosswind)
  whose spread ``sigma`` is fitted on the same training windows: the residual displacement after
  the fit, projected on the integrated downwind and crosswind unit vectors, pooled over windows and
  leads (maximum likelihood under that model). One ``sigma`` per forcing mode: the persistence
  mode's residuals hold the error of the held forcing too.
* ``leeway_table`` -- the published coefficients of the object's OpenDrift category (params
  ``opendrift``) with the table's spread split as OpenDrift splits it and even odds on the
  crosswind side: what an operational planner would run, with no forcing error added.

The members are computed exactly from the windows' forcing integrals since the origin (the lake's
forcing is uniform in space, so a member's displacement is linear in its coefficients): their
mean is the ``leeway_fit`` forecast itself. Coverage pools the test windows of every fold
(consecutive origins overlap, so the windows are not independent; the count is given, no interval).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from leeway.containment import area_m2, ellipses, inside
from leeway.data.windows import FORCING_MODES, INTEGRANDS, TEST, TRAIN
from leeway.leeway_table import LeewayCategory, fitted_category
from leeway.models.baselines import displacement, fit_leeway, leeway_forecast, leeway_regressors

LEVELS = (0.5, 0.9)
ENSEMBLES = {"leeway_fit": "Leeway fit, fitted spread", "leeway_table": "OpenDrift table category"}
COMPONENTS = ("downwind", "crosswind")


def residual_spread(resid: np.ndarray, unit_int: np.ndarray, cross_int: np.ndarray) -> np.ndarray:
    """(position sigma [m], downwind sigma [m/s], crosswind sigma [m/s]) of the residuals ``resid``
    (W, L, 2) under the member model ``resid = s0 n + r_d sigma_d int(e_d) + r_c sigma_c int(e_c)``
    (n, r ~ N(0, 1): an error of the fixes at the origin and at the lead, isotropic, and a leeway
    error constant over the forecast): per component, the mean squared projection of the residual
    on the integrated unit vector at each lead is ``s0^2 + sigma^2 |int e|^2``, fitted by
    non-negative least squares over the leads; s0 is the mean of the two components' fits."""
    from scipy.optimize import nnls

    s0, sig = [], []
    for u in (unit_int, cross_int):
        n2 = np.sum(u ** 2, axis=-1)                                       # (W, L)
        p2 = np.where(n2 > 1e-12, np.sum(resid * u, axis=-1) ** 2 / np.maximum(n2, 1e-12), 0.0)
        A = np.stack([np.ones(n2.shape[1]), n2.mean(axis=0)], axis=1)
        (a, b), _ = nnls(A, p2.mean(axis=0))
        s0.append(a)
        sig.append(np.sqrt(b))
    return np.asarray([np.sqrt(np.mean(s0))] + sig)


def draw(rng: np.random.Generator, n: int, m: int, coef: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per (window, member): r_dw (redrawn while the downwind slope would turn negative, as
    OpenDrift), r_cw and the crosswind side (True: right, the table's CWR)."""
    r_dw = rng.standard_normal((n, m))
    if coef[0, 2] > 0:
        for _ in range(100):
            bad = coef[0, 0] + r_dw * coef[0, 2] < 0
            if not bad.any():
                break
            r_dw[bad] = rng.standard_normal(int(bad.sum()))
    return r_dw, rng.standard_normal((n, m)), rng.random((n, m)) < 0.5


def members(origin: np.ndarray, q: np.ndarray, coef: np.ndarray, r_dw, r_cw, right, fix: np.ndarray | None = None
            ) -> np.ndarray:
    """(n, M, L, 2) absolute member positions from the origins (n, 2) and the forcing integrals since
    the origin ``q`` (n, L, 5 integrands, 2): current + DWL e_d + CWL (e_d turned counter-clockwise)
    integrated, coefficients ``coef`` (3, 4) as :meth:`LeewayCategory.coefficients`; ``fix`` (n, M, 2)
    each member's position error (m), constant over the forecast."""
    cur, wind, unit, cross, unit_cross = (q[:, None, :, INTEGRANDS.index(k)] for k in INTEGRANDS)
    rd, rc = r_dw[:, :, None, None], r_cw[:, :, None, None]
    side = np.where(right[:, :, None], coef[1][None, None], coef[2][None, None])[:, :, None, None, :]
    dw = (coef[0, 0] + rd * coef[0, 2]) * wind + (coef[0, 1] + rd * coef[0, 3]) * unit
    # a positive crosswind leeway points counter-clockwise of downwind: minus the right-turned integrals
    cw = -((side[..., 0] + rc * side[..., 2]) * cross + (side[..., 1] + rc * side[..., 3]) * unit_cross)
    x = origin[:, None, None] + cur + dw + cw
    return x if fix is None else x + fix[:, :, None]


def calibrate(ds: xr.Dataset, groups: np.ndarray, tables: list[LeewayCategory], m: int, seed: int
              ) -> dict[str, np.ndarray]:
    """Coverage of the 50/90 % areas of both ensembles on a forecast-protocol windows file.

    ``groups`` (object,) the category index of each object (as :func:`leeway.models.baselines.leeway_folds`);
    ``tables[g]`` the OpenDrift category of group g. Returns ``coefficient`` (fold, 4), ``sigma``
    (mode, fold, 3: fix m, downwind m/s, crosswind m/s) and, per (ensemble, mode, level, lead), ``hits``, ``count`` and ``area_m2``
    (mean area of the hulls)."""
    rng = np.random.default_rng(seed)
    disp, obj = displacement(ds), ds.window_object.values
    groups = np.asarray(groups)
    n_f, n_l = ds.sizes["fold"], ds.sizes["lead"]
    shape = (len(ENSEMBLES), len(FORCING_MODES), len(LEVELS), n_l)
    hits, count, area = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    coefs, sigmas = np.zeros((n_f, 4)), np.zeros((len(FORCING_MODES), n_f, 3))
    cur_h, reg_h = leeway_regressors(ds, "hindcast")
    for k in range(n_f):
        tr = np.flatnonzero((ds.role.values[k] == TRAIN) & (groups[obj] == groups[k]))
        te = np.flatnonzero(ds.role.values[k] == TEST)
        if not len(te):
            continue
        c = fit_leeway(reg_h[tr], disp[tr] - cur_h[tr])
        coefs[k] = c
        truth = ds.y_out.values[te] + (0.0 if ds.attrs["inputs"] == "paper" else ds.origin.values[te][:, None])
        for j in range(len(FORCING_MODES)):
            q = ds.forcing_integral.values[:, j]                                         # (W, L, 5, 2)
            fit_tr = leeway_forecast(ds, c, tr)[j] - ds.origin.values[tr][:, None]
            sigma = residual_spread(disp[tr] - fit_tr, q[tr, :, INTEGRANDS.index("wind_unit")],
                                    q[tr, :, INTEGRANDS.index("wind_unit_cross")])
            sigmas[j, k] = sigma
            laws = {"leeway_fit": fitted_category("fit", "", c, sigma[1:]), "leeway_table": tables[groups[k]]}
            for e, name in enumerate(ENSEMBLES):
                coef = laws[name].coefficients()
                # the fitted ensemble carries the fitted fix error; the table one has none (as operated)
                fix = sigma[0] * rng.standard_normal((len(te), m, 2)) if name == "leeway_fit" else None
                x = members(ds.origin.values[te].astype(float), q[te].astype(float), coef, *draw(rng, len(te), m, coef),
                            fix=fix)
                for li in range(n_l):
                    for v, level in enumerate(LEVELS):
                        region = ellipses(x[:, :, li], level)
                        hits[e, j, v, li] += inside(region, truth[:, li]).sum()
                        count[e, j, v, li] += len(te)
                        area[e, j, v, li] += area_m2(region).sum()
    return {"coefficient": coefs, "sigma": sigmas, "hits": hits, "count": count, "area_m2": area / np.maximum(count, 1)}


def calibration_dataset(results: dict[int, dict], leads: dict[int, np.ndarray], folds: list[str]) -> xr.Dataset:
    """One dataset of every t_h's :func:`calibrate` result (t_h, ...; leads by index)."""
    ths = sorted(results)
    stack = lambda k: np.stack([results[t][k] for t in ths])
    A = lambda units, long_name: {"units": units, "long_name": long_name}
    cov = stack("hits") / np.maximum(stack("count"), 1)
    dims = ("t_h", "ensemble", "mode", "level", "lead_index")
    return xr.Dataset(
        {"coverage": (dims, cov, A("1", "fraction of held-out true positions inside the area")),
         "area_m2": (dims, stack("area_m2"), A("m2", "mean area of the containment ellipses")),
         "count": (dims, stack("count").astype(np.int32), A("1", "forecast origins scored")),
         "lead_s": (("t_h", "lead_index"), np.stack([leads[t] for t in ths]), A("s", "lead time")),
         "coefficient": (("t_h", "fold", "leeway_term"), stack("coefficient"),
                         A("various", "a_d (-), b_d (m/s), a_c (-), b_c (m/s) of the fitted leeway law "
                                      "(crosswind to the right of downwind), fitted without the fold's object")),
         "sigma": (("t_h", "mode", "fold", "spread"), stack("sigma"),
                   A("various", "fitted spread: fix error (m), downwind and crosswind leeway (m/s)"))},
        coords={"t_h": ("t_h", ths, A("s", "time horizon")), "ensemble": ("ensemble", list(ENSEMBLES), A("1", "ensemble")),
                "mode": ("mode", list(FORCING_MODES), A("1", "forcing-forecast mode")),
                "level": ("level", list(LEVELS), A("1", "nominal containment")),
                "fold": ("fold", folds, A("1", "held-out object")),
                "leeway_term": ("leeway_term", ["a_d", "b_d", "a_c", "b_c"], A("1", "leeway coefficient")),
                "spread": ("spread", ["fix_m", "downwind_mps", "crosswind_mps"], A("1", "spread term"))})


def markdown(ds: xr.Dataset, members: int) -> str:
    """reports/calibration.md: coverage of the 50/90 % areas per lead, both ensembles and modes."""
    show = sorted({0, 1, 4, ds.sizes["lead_index"] - 1})
    lines = ["# Calibration of the leeway ensembles' search areas (lake hold-out)", "",
             "Fraction of the held-out objects' true positions inside the ensemble's 50 % and 90 % containment "
             "areas (`leeway.containment`: the members' Mahalanobis ellipse through the member of rank ceil(q (M + 1)); "
             f"{members} members per forecast origin, forecast protocol, every fold's test windows pooled; "
             "consecutive origins overlap, so the windows are not independent). A calibrated area holds the "
             "truth at its nominal rate; below it the area is too small. `leeway_fit`: the fitted leeway law with "
             "its spread (fix error and leeway error) fitted on the training objects; `leeway_table`: the object's "
             "OpenDrift category, with the table's spread and no fix or forcing error. Written by stage calibrate "
             "(`leeway.evaluation.calibration`).", ""]
    for mode in ds.mode.values:
        lines += [f"## Forcing mode `{mode}`", "",
                  "| t_h (s) | lead (s) | origins | fit 50 % | fit 90 % | fit 90 % area (m²) | table 50 % | table 90 % "
                  "| table 90 % area (m²) |", "|---|---|---|---|---|---|---|---|---|"]
        for th in ds.t_h.values:
            for li in show:
                c = ds.coverage.sel(t_h=th, mode=mode).isel(lead_index=li)
                a = ds.area_m2.sel(t_h=th, mode=mode, level=0.9).isel(lead_index=li)
                n = int(ds["count"].sel(t_h=th, mode=mode).isel(lead_index=li, ensemble=0, level=0))
                row = [f"{th}", f"{float(ds.lead_s.sel(t_h=th).isel(lead_index=li)):g}", f"{n}"]
                for e in ENSEMBLES:
                    row += [f"{float(c.sel(ensemble=e, level=q)):.2f}" for q in LEVELS]
                    row.append(f"{float(a.sel(ensemble=e)):.3g}")
                lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    fit90 = ds.coverage.sel(ensemble="leeway_fit", level=0.9, mode="hindcast")
    lines += [f"90 % area of the fitted ensemble, hindcast forcing: coverage {float(fit90.min()):.2f}-"
              f"{float(fit90.max()):.2f} over every t_h and lead.", ""]
    return "\n".join(lines)
