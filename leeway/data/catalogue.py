"""The object catalogue: the lake's objects (``data/objects.yaml``) and a drifter set's object
types (``datasets.<name>.catalogue``) are one kind of thing, read by one loader.

Each entry: ``id`` (file names; what a track's ``object_type`` names), ``name``, ``kind``
(inflatable / rigid / person), ``description`` (the text the sentence transformer embeds),
``mass_kg``, ``air_area_m2`` (A_a), ``water_area_fraction`` (A_w / A_a; a drogue adds water area),
optionally ``opendrift_category`` (its OpenDrift Leeway OBJKEY; without one the ``opendrift``
params map its kind), and the coefficients: ``cd`` and ``cl`` given directly, or ``silhouette_m``
(plan-view polygon, metres, counter-clockwise) for the coefficient CNN
(:func:`leeway.models.coefficients.predict.catalogue_coefficients`, the one place a silhouette becomes
C_D / C_L).  As in the paper, one C_D / C_L pair serves the air and the water forces.
"""

from __future__ import annotations

import difflib
from pathlib import Path

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from leeway.errors import ParamsError


def polygon_area(pts: np.ndarray) -> float:
    """Signed shoelace area of a closed polygon (positive counter-clockwise)."""
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def check_polygon(pts: np.ndarray) -> None:
    """A simple polygon (finite, no self-intersection, non-zero area), or ValueError saying why."""
    from shapely.geometry import Polygon
    from shapely.validation import explain_validity

    if not np.all(np.isfinite(pts)):
        raise ValueError("the polygon has non-finite coordinates")
    poly = Polygon(pts)
    if not poly.is_valid:
        raise ValueError(f"not a simple polygon: {explain_validity(poly)}")
    if poly.area <= 0:
        raise ValueError("the polygon has zero area")


class CatalogueObject(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(pattern=r"^[a-z][a-z0-9_]*$", description="identifier used in file names")
    name: str = Field(min_length=1)
    kind: str = Field(pattern="^(inflatable|rigid|person)$")
    description: str = Field(min_length=10)
    mass_kg: float = Field(gt=0, description="m_o [kg]")
    air_area_m2: float = Field(gt=0, description="A_a, area exposed to wind [m^2]")
    water_area_fraction: float = Field(gt=0, le=20, description="A_w / A_a")
    opendrift_category: str | None = Field(None, min_length=1)
    cd: float | None = Field(None, gt=0, le=5)
    cl: float | None = Field(None, ge=-3, le=3)
    silhouette_m: list[tuple[float, float]] | None = Field(None, min_length=3)

    @model_validator(mode="after")
    def _coefficients_or_silhouette(self) -> CatalogueObject:
        if (self.cd is None) != (self.cl is None):
            raise ValueError("cd and cl go together (or give neither and a silhouette_m)")
        if self.cd is None and self.silhouette_m is None:
            raise ValueError("needs cd and cl, or a silhouette_m for the coefficient CNN")
        return self

    @field_validator("opendrift_category")
    @classmethod
    def _known_category(cls, key):
        """A category of OpenDrift's Leeway table (read as data), checked here, not by a later stage."""
        if key is None:
            return key
        from leeway.leeway_table import load_categories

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
            check_polygon(np.asarray(pts, float))
        return pts

    @property
    def water_area_m2(self) -> float:
        """A_w, area facing the water [m^2]."""
        return self.water_area_fraction * self.air_area_m2

    @property
    def submersion_rate(self) -> float:
        """gamma = A_w / (A_w + A_a) (paper §II-C)."""
        return self.water_area_m2 / (self.water_area_m2 + self.air_area_m2)

    def category(self, by_kind: dict[str, str]) -> str:
        """Its OpenDrift Leeway category: its own, or the one ``by_kind`` maps its kind to."""
        if self.opendrift_category:
            return self.opendrift_category
        if self.kind not in by_kind:
            raise ParamsError(f"object {self.id}: kind {self.kind!r} has no OpenDrift category (give opendrift_category)")
        return by_kind[self.kind]


class Catalogue(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    objects: list[CatalogueObject] = Field(min_length=1)

    @field_validator("objects")
    @classmethod
    def _unique_ids(cls, objs: list[CatalogueObject]) -> list[CatalogueObject]:
        ids = [o.id for o in objs]
        if len(set(ids)) != len(ids):
            raise ValueError(f"object ids must be unique, got {ids}")
        return objs


def load_catalogue(path: str | Path = "data/objects.yaml", param: str | None = None) -> list[CatalogueObject]:
    """Read and validate an object catalogue; one :class:`ParamsError` naming the file (and the
    params key that names it, ``param``) and every bad key."""
    path = Path(path)
    where = f" ({param})" if param else ""
    try:
        raw = yaml.safe_load(path.read_text())
        return Catalogue.model_validate(raw).objects
    except FileNotFoundError:
        raise ParamsError(f"{path}: object catalogue not found{where}") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ParamsError(f"{path}: not valid YAML: {exc}") from None
    except ValidationError as exc:
        lines = [f"{path}: invalid object catalogue{where}"]
        lines += [f"  {'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()]
        raise ParamsError("\n".join(lines)) from None
