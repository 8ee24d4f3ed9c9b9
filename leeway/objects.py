"""The leeway objects of ``data/objects.yaml``: areas, masses, descriptions, silhouettes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from leeway.params import ParamsError


class LeewayObject(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(pattern=r"^[a-z][a-z0-9_]*$", description="identifier used in file names")
    name: str = Field(min_length=1)
    kind: str = Field(pattern="^(inflatable|rigid)$")
    air_area_m2: float = Field(gt=0, description="A_a, area exposed to wind [m^2]")
    mass_kg: float = Field(gt=0, description="m_o [kg]")
    water_area_fraction: float = Field(gt=0, le=1, description="A_w / A_a")
    description: str = Field(min_length=10)
    silhouette_m: list[tuple[float, float]] = Field(min_length=3)

    @field_validator("silhouette_m")
    @classmethod
    def _polygon_has_area(cls, pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
        if abs(polygon_area(np.asarray(pts))) < 1e-6:
            raise ValueError("silhouette polygon has no area")
        return pts

    @property
    def water_area_m2(self) -> float:
        """A_w, area facing the water [m^2]."""
        return self.water_area_fraction * self.air_area_m2

    @property
    def submersion_rate(self) -> float:
        """gamma = A_w / (A_w + A_a) (paper §II-C)."""
        return self.water_area_m2 / (self.water_area_m2 + self.air_area_m2)


class ObjectCatalogue(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    objects: list[LeewayObject] = Field(min_length=1)

    @field_validator("objects")
    @classmethod
    def _unique_ids(cls, objs: list[LeewayObject]) -> list[LeewayObject]:
        ids = [o.id for o in objs]
        if len(set(ids)) != len(ids):
            raise ValueError(f"object ids must be unique, got {ids}")
        return objs


def polygon_area(pts: np.ndarray) -> float:
    """Signed shoelace area of a closed polygon (positive counter-clockwise)."""
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def load_objects(path: str | Path = "data/objects.yaml") -> list[LeewayObject]:
    """Read and validate the object catalogue."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
        return ObjectCatalogue.model_validate(raw).objects
    except FileNotFoundError:
        raise ParamsError(f"{path}: object catalogue not found") from None
    except yaml.YAMLError as exc:
        raise ParamsError(f"{path}: not valid YAML: {exc}") from None
    except ValidationError as exc:
        lines = [f"{path}: invalid object catalogue"]
        for e in exc.errors():
            key = ".".join(str(p) for p in e["loc"])
            lines.append(f"  {key}: {e['msg']}")
        raise ParamsError("\n".join(lines)) from None
