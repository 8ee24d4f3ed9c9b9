"""The object-type catalogue of a drifter dataset (``drifters.catalogue``, YAML).

Each type: ``id`` (what the tracks' ``object_type`` attribute names), ``name``, ``kind``
(inflatable / rigid / person), ``description`` (the text the sentence transformer embeds),
``mass_kg``, ``air_area_m2`` (A_a), ``water_area_fraction`` (A_w / A_a), ``opendrift_category``
(its OpenDrift Leeway OBJKEY, for the OpenDrift baseline), and the coefficients: either ``cd`` and
``cl`` given directly, or ``silhouette_m`` (plan-view polygon, metres) for the coefficient CNN of
the ``coefficients`` stage (as the lake objects get theirs).  As in the paper, one C_D/C_L pair
serves the air and the water forces.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from leeway.errors import ParamsError


class ObjectType(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    name: str = Field(min_length=1)
    kind: str = Field(pattern="^(inflatable|rigid|person)$")
    description: str = Field(min_length=10)
    mass_kg: float = Field(gt=0)
    air_area_m2: float = Field(gt=0)
    water_area_fraction: float = Field(gt=0, le=20)
    opendrift_category: str = Field(min_length=1)
    cd: float | None = Field(None, gt=0, le=5)
    cl: float | None = Field(None, ge=-3, le=3)
    silhouette_m: list[tuple[float, float]] | None = Field(None, min_length=3)

    @model_validator(mode="after")
    def _coefficients_or_silhouette(self) -> ObjectType:
        direct = self.cd is not None and self.cl is not None
        if not direct and self.silhouette_m is None:
            raise ValueError("needs cd and cl, or a silhouette_m for the coefficient CNN")
        if (self.cd is None) != (self.cl is None):
            raise ValueError("cd and cl go together (or give neither and a silhouette_m)")
        return self

    @field_validator("opendrift_category")
    @classmethod
    def _known_category(cls, key):
        """A category of OpenDrift's Leeway table (read as data), checked here, not by a later stage."""
        import difflib

        from leeway.objectprop import load_categories

        keys = list(load_categories())
        if key not in keys:
            near = difflib.get_close_matches(key, keys, n=3, cutoff=0.6)
            raise ValueError(f"{key!r} is not an OpenDrift Leeway category"
                             + (f" (nearest: {', '.join(near)})" if near else " (`leeway forecast --list-categories`)"))
        return key

    @field_validator("silhouette_m")
    @classmethod
    def _simple_polygon(cls, pts):
        if pts is not None:
            from leeway.coefficients.silhouettes import check_polygon
            check_polygon(np.asarray(pts, float))
        return pts

    @property
    def water_area_m2(self) -> float:
        return self.water_area_fraction * self.air_area_m2

    @property
    def submersion_rate(self) -> float:
        return self.water_area_m2 / (self.water_area_m2 + self.air_area_m2)


class TypeCatalogue(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    types: list[ObjectType] = Field(min_length=2)

    @field_validator("types")
    @classmethod
    def _unique(cls, types):
        ids = [t.id for t in types]
        if len(set(ids)) != len(ids):
            raise ValueError(f"type ids must be unique, got {ids}")
        return types


def load_catalogue(path: str | Path) -> list[ObjectType]:
    """Read and validate a type catalogue; :class:`ParamsError` naming the file and key."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
        return TypeCatalogue.model_validate(raw).types
    except FileNotFoundError:
        raise ParamsError(f"{path}: type catalogue not found (drifters.catalogue)") from None
    except yaml.YAMLError as exc:
        raise ParamsError(f"{path}: not valid YAML: {exc}") from None
    except ValidationError as exc:
        lines = [f"{path}: invalid type catalogue"]
        lines += [f"  {'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()]
        raise ParamsError("\n".join(lines)) from None


def type_coefficients(types: list[ObjectType], params, weights: str | Path = "data/coefficients/lightweight_cnn.npz"
                      ) -> tuple[np.ndarray, list[str]]:
    """(T, 2) C_D, C_L of every type (given, or the lightweight CNN on its silhouette) and, per type,
    where the pair came from."""
    out, source = np.zeros((len(types), 2)), []
    need_cnn = [t for t in types if t.cd is None]
    if need_cnn:
        from leeway.cfd.geometry import rasterise
        from leeway.coefficients.cnn import build
        from leeway.coefficients.silhouettes import normalised_silhouette
        from leeway.coefficients.train import check_images, load_weights, predict
        weights = Path(weights)
        if not weights.is_file():
            raise ParamsError(f"{weights}: no trained coefficient CNN for the silhouettes of "
                              f"{[t.id for t in need_cnn]} (run `dvc repro coefficients`, or give cd and cl)")
        g, c = params.geometries, params.coefficients
        model = build("lightweight_cnn", 0, g.image_pixels)
        extra = load_weights(model, weights)
        imgs = np.stack([rasterise(normalised_silhouette(t.silhouette_m, c.object_size_lref, c.object_angle_deg),
                                   g.image_pixels, g.image_extent) for t in need_cnn])
        pred = predict(model, check_images(imgs, g.image_pixels, "type silhouettes"), extra["mean"], extra["std"])
        cnn = {t.id: p for t, p in zip(need_cnn, pred)}
    for i, t in enumerate(types):
        if t.cd is not None:
            out[i] = (t.cd, t.cl)
            source.append("given")
        else:
            out[i] = cnn[t.id]
            source.append("lightweight CNN on the silhouette")
    return out, source
