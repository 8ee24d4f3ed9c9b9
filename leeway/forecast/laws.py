"""The leeway law of the object a forecast is asked for (:func:`resolve_object`):

* a catalogue object (``data/objects.yaml``) -> its category by its kind (params ``opendrift``:
  inflatable -> a life raft, rigid -> a skiff), or a category given by key: the published leeway
  coefficients (OpenDrift's ``OBJECTPROP.DAT``, models ``table``, ``recent-error`` and ``opendrift``);
* ``leeway-fit`` -- the leeway law fitted on the lake hold-out by stage ``calibrate``
  (``data/calibration/leeway_fit.nc``): for a catalogue object, the coefficients fitted *without*
  it (its leave-one-object-out fold) and the spread fitted on the other objects, at the longest t_h;

A **new object** (``--silhouette``, ``--description``, ``--air-area``, ``--water-area``) gets its
law from physics and language: the trained CNN gives C_D, C_L of its silhouette; the steady balance
of air and water drag ``rho_a C_D,a A_a |W - u| (W - u) = rho_w C_D,w A_w |u - c| (u - c)`` gives a
downwind leeway ``sqrt(rho_a C_D,a A_a / (rho_w C_D,w A_w)) U10`` (for leeway << wind). With the
paper's one pair of coefficients for both media (``coefficients`` stage), C_D cancels, and the lift
does too: a plan-view silhouette cannot say which way the object sails crosswind. So the crosswind
leeway and the spread come from the table category whose description is nearest to the object's
(sentence-transformer cosine similarity, the paper's embedding model), and the downwind slope from
the balance.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from leeway.errors import UsageError
from leeway.forecast.request import ForecastRequest, RequestError, fld
from leeway.leeway_table import LeewayCategory, category, fitted_category, load_categories

CALIBRATION = Path("data/calibration/leeway_fit.nc")


def fitted_law(object_id: str, path: str | Path = CALIBRATION) -> tuple[LeewayCategory, dict]:
    """The fitted leeway law of a catalogue object from its own leave-one-out fold (causal: its own
    drift never entered the fit), at the longest t_h, spread of the hindcast fit."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise UsageError(f"{path}: no fitted leeway laws; `dvc repro calibrate` makes them")
    with xr.open_dataset(path) as ds:
        folds = [str(f) for f in ds.fold.values]
        if object_id not in folds:
            raise RequestError("object_id", f"{fld('model')} leeway-fit: no law fitted for {object_id!r} in {path} "
                               f"(objects {folds}); a new object has none: use {fld('model')} table or opendrift")
        th = int(ds.t_h.values.max())
        c = ds.coefficient.sel(t_h=th, fold=object_id).values
        s = ds.sigma.sel(t_h=th, mode="hindcast", fold=object_id).values
    law = fitted_category(f"FIT-{object_id}", f"leeway law fitted without {object_id} (lake, t_h {th} s)", c, s[1:])
    return law, {"t_h_s": th, "fix_error_m": float(s[0])}


# the table's abbreviations, spelled out so that a plain description finds its category
ABBREVIATIONS = {"PIW": "person in the water", "PFD": "personal flotation device (life jacket)"}


def category_text(description: str) -> str:
    import re

    for short, long in ABBREVIATIONS.items():
        description = re.sub(rf"\b{short}\b", long, description)
    return description


def nearest_category(description: str) -> tuple[LeewayCategory, float]:
    """The table category whose description (abbreviations spelled out) is nearest (cosine
    similarity of sentence embeddings) to ``description``."""
    from leeway.data.embeddings import embed

    cats = list(load_categories().values())
    vec = embed([description] + [category_text(c.description) for c in cats])
    vec = vec / np.linalg.norm(vec, axis=1, keepdims=True)
    sim = vec[1:] @ vec[0]
    i = int(np.argmax(sim))
    return cats[i], float(sim[i])


def new_object_law(silhouette: str | Path, description: str, air_area: float, water_area: float, params,
                   weights: str | Path | None = None, model_name: str = "lightweight_cnn") -> tuple[LeewayCategory, dict]:
    """The leeway law of a new object (see the module docstring) and what it came from."""
    from leeway.drag import RHO_AIR, RHO_WATER
    from leeway.models.coefficients.predict import predict_silhouette

    if not description or not description.strip():
        raise RequestError("new_object.description", f"{fld('new_object.description')}: the object's description "
                           "text is empty")
    for name, a in (("air_area_m2", air_area), ("water_area_m2", water_area)):
        if a is None or not np.isfinite(a) or a <= 0:
            raise RequestError(f"new_object.{name}", f"{fld('new_object.' + name)} {a}: expected an area in m2 > 0")
    cd, cl = predict_silhouette(silhouette, params, model_name, weights)
    near, sim = nearest_category(description)
    cd_air = cd_water = cd                       # the paper's one pair of coefficients for both media
    slope = 100.0 * np.sqrt(RHO_AIR * cd_air * air_area / (RHO_WATER * cd_water * water_area))
    law = replace(near, key=f"NEW~{near.key}", dw_slope=float(slope), dw_offset=0.0,
                  description=f"new object: downwind from drag balance, crosswind and spread of {near.key}")
    return law, {"cd": cd, "cl": cl, "nearest_category": near.key, "similarity": sim,
                 "downwind_slope_percent": float(slope), "air_area_m2": air_area, "water_area_m2": water_area}


def object_category(object_id: str | None, category_key: str | None, params_path="params.yaml",
                    objects_path="data/objects.yaml") -> tuple[str, LeewayCategory]:
    """The leeway category of a catalogue object (by its kind) or a category given by key."""
    if category_key:
        return category_key, category(category_key)
    from leeway.data.catalogue import load_catalogue
    from leeway.params import load_params

    objs = {o.id: o for o in load_catalogue(objects_path)}
    if object_id not in objs:
        raise RequestError("object_id", f"unknown object {object_id!r}; catalogue objects ({objects_path}): "
                           f"{sorted(objs)}; or give {fld('category')} (a leeway category)")
    od = load_params(params_path).opendrift
    return object_id, category(objs[object_id].category({"inflatable": od.inflatable, "rigid": od.rigid}))


def resolve_object(req: ForecastRequest) -> tuple[str, LeewayCategory | None, dict]:
    """(object id, leeway law, where the law came from) of a validated request; the law is None for a
    learned model of the pipeline (its networks carry the physics they correct)."""
    if req.new_object is not None:
        from leeway.params import load_params

        n = req.new_object
        law, info = new_object_law(n.silhouette, n.description, n.air_area_m2, n.water_area_m2,
                                   load_params(req.params), n.cnn_weights)
        return n.name, law, info
    if req.learned:
        return req.object_id, None, {}
    if req.model == "leeway-fit":
        law, info = fitted_law(req.object_id, req.calibration)
        return req.object_id, law, info
    oid, law = object_category(req.object_id, req.category, req.params, req.objects)
    return oid, law, {}
