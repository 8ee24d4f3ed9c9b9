"""The six primitive families of the paper's CFD dataset (§II-B.1), plus the circle used for
validation, as one geometry description shared by the mesher and the image rasteriser.

Lengths are in units of the reference length ``L_ref`` (the CFD's non-dimensional unit).
A shape of ``size`` s has its characteristic length ``c = s`` (the definition per family
is in :data:`CHARACTERISTIC_LENGTH`); with the fluid and the free stream fixed, its
Reynolds number is ``Re_ref * c`` and its coefficients are normalised by ``c``
(paper Eq. for C_D, C_L).  The angle is the orientation of the shape's own x-axis to the
free stream (counter-clockwise, degrees).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

FAMILIES = ("ellipse", "half_circle", "rhombus", "rectangle", "square", "triangle")
ALL_SHAPES = FAMILIES + ("circle",)

CHARACTERISTIC_LENGTH = {
    "circle": "diameter",
    "ellipse": "major axis",
    "half_circle": "diameter (the flat side)",
    "rhombus": "long diagonal",
    "rectangle": "long side",
    "square": "side",
    "triangle": "base (an isosceles triangle of height aspect * base)",
}


@dataclass(frozen=True)
class Shape:
    """A 2-D body: family, characteristic length ``size``, ``angle_deg`` and an aspect ratio
    (minor/major extent) for the families that have one."""

    family: str
    size: float = 1.0
    angle_deg: float = 0.0
    aspect: float = 0.5

    def __post_init__(self):
        if self.family not in ALL_SHAPES:
            raise ValueError(f"unknown shape family {self.family!r}; expected one of {ALL_SHAPES}")
        if not self.size > 0:
            raise ValueError(f"shape size must be positive, got {self.size}")
        if not 0.05 <= self.aspect <= 1.0:
            raise ValueError(f"shape aspect must be in [0.05, 1], got {self.aspect}")

    @property
    def characteristic_length(self) -> float:
        return self.size

    @property
    def is_smooth(self) -> bool:
        """Circle and ellipse are meshed as curves; the others as polygons."""
        return self.family in ("circle", "ellipse")

    def as_dict(self) -> dict:
        return asdict(self)


def outline(shape: Shape, n_curve: int = 128) -> np.ndarray:
    """Counter-clockwise outline (n, 2) of the body, rotated by its angle, centred on its
    area centroid.  Curved parts are sampled with ``n_curve`` points per full turn."""
    s, a = shape.size, shape.aspect
    f = shape.family
    if f == "circle":
        t = np.linspace(0, 2 * np.pi, n_curve, endpoint=False)
        pts = 0.5 * s * np.c_[np.cos(t), np.sin(t)]
    elif f == "ellipse":
        t = np.linspace(0, 2 * np.pi, n_curve, endpoint=False)
        pts = 0.5 * s * np.c_[np.cos(t), a * np.sin(t)]
    elif f == "half_circle":
        t = np.linspace(0, np.pi, n_curve // 2 + 1)
        pts = 0.5 * s * np.c_[np.cos(t), np.sin(t)]  # flat side on y = 0, closed by the chord
    elif f == "rhombus":
        pts = 0.5 * s * np.array([[1, 0], [0, a], [-1, 0], [0, -a]], float)
    elif f == "rectangle":
        pts = 0.5 * s * np.array([[1, -a], [1, a], [-1, a], [-1, -a]], float)
    elif f == "square":
        pts = 0.5 * s * np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]], float)
    else:  # triangle: isosceles, base along x
        h = a * s
        pts = np.array([[-0.5 * s, 0.0], [0.5 * s, 0.0], [0.0, h]])
    pts = pts - polygon_centroid(pts)
    th = np.deg2rad(shape.angle_deg)
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    return pts @ rot.T


def polygon_centroid(pts: np.ndarray) -> np.ndarray:
    x, y = pts[:, 0], pts[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6 * area)


def random_shapes(n: int, rng: np.random.Generator, size_range=(0.6, 1.4),
                  aspect_range=(0.3, 0.8)) -> list[Shape]:
    """``n`` random primitives, the families in turn, random size, aspect and orientation."""
    shapes = []
    for i in range(n):
        fam = FAMILIES[i % len(FAMILIES)]
        shapes.append(Shape(fam, size=float(rng.uniform(*size_range)),
                            angle_deg=float(rng.uniform(0.0, 180.0)),
                            aspect=float(rng.uniform(*aspect_range)) if fam != "square" else 1.0))
    return shapes


def rasterise(polygon: np.ndarray, pixels: int = 128, extent: float = 2.5,
              supersample: int = 4) -> np.ndarray:
    """Grayscale image (pixels x pixels, uint8, body = 255) of a polygon in a square window
    of side ``extent`` centred on the origin (x to the right, y up), anti-aliased by
    ``supersample``^2 samples per pixel.  gmsh cannot render headless; Pillow draws it."""
    from PIL import Image, ImageDraw

    n = pixels * supersample
    scale = n / extent
    xy = [((x + extent / 2) * scale, (extent / 2 - y) * scale) for x, y in polygon]
    img = Image.new("L", (n, n), 0)
    ImageDraw.Draw(img).polygon(xy, fill=255)
    return np.asarray(img.resize((pixels, pixels), Image.Resampling.BOX), dtype=np.uint8)


def geometries_dataset(rows: list, images: list, failed: list[str], pixels: int, extent: float):
    """The meshed geometries (``rows`` = [(name, Shape, cells)]) with their ``pixels``-square images
    of side ``extent`` and the "name: reason" of those that failed to mesh: ``geometries.nc``."""
    import xarray as xr

    px = (np.arange(pixels) + 0.5) / pixels * extent - extent / 2
    attrs = lambda u, n: {"units": u, "long_name": n}
    return xr.Dataset(
        {
            "family": ("geometry", [s.family for _, s, _ in rows], attrs("1", "shape family")),
            "size": ("geometry", [s.size for _, s, _ in rows], attrs("L_ref", "characteristic length c")),
            "angle_deg": ("geometry", [s.angle_deg for _, s, _ in rows],
                          attrs("degree", "orientation to the free stream, counter-clockwise")),
            "aspect": ("geometry", [s.aspect for _, s, _ in rows], attrs("1", "minor/major extent ratio")),
            "n_cells": ("geometry", np.array([n for *_, n in rows], np.int32), attrs("1", "mesh cells")),
            "mesh_file": ("geometry", [f"{name}.msh" for name, *_ in rows], attrs("1", "mesh file in data/cfd/meshes")),
            "image": (("geometry", "y", "x"), np.stack(images),
                      attrs("1", "grayscale silhouette, 255 = body; row 0 is the top (largest y)")),
        },
        coords={
            "geometry": ("geometry", [name for name, *_ in rows], attrs("1", "geometry identifier")),
            "y": ("y", px[::-1], attrs("L_ref", "image row centre")),
            "x": ("x", px, attrs("L_ref", "image column centre")),
        },
        attrs={"characteristic_length": "; ".join(f"{k}: {v}" for k, v in CHARACTERISTIC_LENGTH.items()),
               "failed": "; ".join(failed) or "none"},
    )
