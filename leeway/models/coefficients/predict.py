"""C_D, C_L of a new silhouette from a trained coefficient CNN: a 128x128 grayscale image or a
polygon (YAML/JSON list of [x, y] metres, or a mapping with ``silhouette_m``) drawn as the
pipeline draws the catalogue objects."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from leeway.errors import ParamsError

log = logging.getLogger("leeway.coefficients")


def silhouette_image(src: str | Path, params, size: float = 1.0, angle: float = 0.0) -> np.ndarray:
    """The (1, H, W) checked image of a silhouette file (see the module docstring)."""
    import yaml

    from leeway.cfd.geometry import rasterise
    from leeway.models.coefficients.silhouettes import normalised_silhouette
    from leeway.models.coefficients.train import ImageError, check_images

    g = params.geometries
    src = Path(src)
    if not src.is_file():
        raise ParamsError(f"{src}: no such file")
    if src.suffix.lower() in (".yaml", ".yml", ".json"):
        try:
            data = yaml.safe_load(src.read_text())
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f"{src}:{mark.line + 1}" if mark is not None else f"{src}"
            raise ImageError(f"{where}: not valid YAML/JSON: {getattr(exc, 'problem', None) or exc}") from None
        poly = data.get("silhouette_m", data) if isinstance(data, dict) else data
        try:
            pts = normalised_silhouette(poly, size, angle)
        except (ValueError, TypeError) as exc:
            raise ImageError(f"{src}: {exc}") from None
        img = rasterise(pts, g.image_pixels, g.image_extent)
    else:
        from PIL import Image, UnidentifiedImageError
        try:
            im = Image.open(src)
            im.load()
        except (UnidentifiedImageError, OSError, SyntaxError) as exc:
            raise ImageError(f"{src}: not a readable image: {exc}") from None
        if im.mode not in ("L", "1", "I;16", "I", "F"):
            raise ImageError(f"{src}: mode {im.mode}; expected a single-channel grayscale image")
        img = np.asarray(im.convert("L"))
    return check_images(img, g.image_pixels, str(src))


def predict_silhouette(src: str | Path, params, model_name: str = "lightweight_cnn", weights: str | Path | None = None,
                       size: float = 1.0, angle: float = 0.0) -> tuple[float, float]:
    """(C_D, C_L) of a silhouette file by the trained CNN ``model_name``."""
    import math
    import zipfile

    from leeway.models.coefficients.cnn import VARIANTS, build
    from leeway.models.coefficients.train import load_weights, predict

    if model_name not in VARIANTS:
        raise ParamsError(f"--model {model_name!r}: expected one of {list(VARIANTS)}")
    for opt, v, ok, what in (("--size", size, lambda x: x > 0, "a positive characteristic length (m)"),
                             ("--angle", angle, lambda x: True, "an angle in degrees")):
        if not (math.isfinite(v) and ok(v)):
            raise ParamsError(f"{opt} {v}: expected {what}")
    x = silhouette_image(src, params, size, angle)
    weights = Path(weights or f"data/coefficients/{model_name}.npz")
    if not weights.is_file():
        raise ParamsError(f"{weights}: no trained weights (run `dvc repro coefficients`)")
    model = build(model_name, 0, params.geometries.image_pixels)
    try:
        extra = load_weights(model, weights)
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        raise ParamsError(f"{weights}: not weights of {model_name} saved by the coefficients stage ({str(exc)[:160]})"
                          ) from None
    if "mean" not in extra or "std" not in extra:
        raise ParamsError(f"{weights}: no label standardisation (mean/std) in the file; expected weights saved by "
                          "the coefficients stage")
    cd, cl = predict(model, x, extra["mean"], extra["std"])[0]
    return float(cd), float(cl)


def catalogue_coefficients(objects: list, params, predict_images) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(O, 2) C_D, C_L of every catalogue object, where each pair came from, and the (O, H, W)
    images the CNN saw (zeros for an object with given coefficients).  ``predict_images`` maps
    checked images (n, H, W) to (n, 2): a trained CNN (:func:`cnn_predictor`)."""
    from leeway.models.coefficients.silhouettes import object_image
    from leeway.models.coefficients.train import check_images

    g, c = params.geometries, params.coefficients
    imgs = np.zeros((len(objects), g.image_pixels, g.image_pixels), np.uint8)
    need = [i for i, o in enumerate(objects) if o.cd is None]
    out, source = np.zeros((len(objects), 2)), []
    if need:
        for i in need:
            imgs[i] = object_image(objects[i], c.object_size_lref, c.object_angle_deg, g.image_pixels, g.image_extent)
        pred = np.asarray(predict_images(check_images(imgs[need], g.image_pixels, "catalogue silhouettes")))
        out[need] = pred
    for i, o in enumerate(objects):
        if o.cd is not None:
            out[i] = (o.cd, o.cl)
            source.append("given")
        else:
            source.append("lightweight CNN on the silhouette")
    return out, source, imgs


def cnn_predictor(weights: str | Path, params, objects: list, model_name: str = "lightweight_cnn"):
    """The predict function of trained weights saved by the coefficients stage (only loaded when
    some object has no given coefficients)."""
    from leeway.models.coefficients.cnn import build
    from leeway.models.coefficients.train import load_weights, predict

    need = [o.id for o in objects if o.cd is None]
    weights = Path(weights)
    if need and not weights.is_file():
        raise ParamsError(f"{weights}: no trained coefficient CNN for the silhouettes of {need} "
                          "(run `dvc repro coefficients`, or give cd and cl)")
    state = {}

    def run(x):
        if not state:
            state["model"] = build(model_name, 0, params.geometries.image_pixels)
            state["extra"] = load_weights(state["model"], weights)
        return predict(state["model"], x, state["extra"]["mean"], state["extra"]["std"])
    return run


def coefficient_cnn(dataset, objects: list, params, name: str):
    """The CNN predictor a dataset's objects without C_D/C_L use (``datasets.<name>.coefficients_from``):
    the coefficients stage's weights, or none when the catalogue is to give every coefficient, in which
    case an object without cd/cl is refused by key before any work."""
    from leeway.params import CNN_COEFFICIENTS

    need = [o.id for o in objects if o.cd is None]
    if dataset.coefficients_given():
        if need:
            raise ParamsError(f"datasets.{name}.coefficients_from = {dataset.coefficients_from!r} (the catalogue): "
                              f"objects {need} give no cd and cl; give them, or set it to {CNN_COEFFICIENTS} (the "
                              "coefficient CNN on their silhouettes)")
        return None
    if not need:
        log.info("datasets.%s: every object gives cd and cl; `coefficients_from: %s` would keep the CNN and the CFD "
                 "off this dataset's path", name, dataset.catalogue)
    return cnn_predictor(Path(dataset.coefficients_from) / "lightweight_cnn.npz", params, objects)
