"""A persistent, content-addressed store of solved CFD cases.

A case's key is the SHA-256 of everything that decides its result: the shape, the Reynolds number,
the solver settings (the whole ``cfd`` section the case runs with), the bytes of its mesh file
(or, when the case meshes itself, the mesh settings in that section) and the source of the solver
(``leeway/cfd/*.py``).  A sweep looks every case up first and solves only the misses; each solved
case is stored the moment it finishes, so an interrupted or extended sweep (more geometries, a new
Reynolds number) redoes nothing that is already known, and a changed setting or solver can never
return a stale result.  Files: ``<key>.nc``, written atomically.
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from pathlib import Path

import xarray as xr

from leeway.io import atomic_path

CFD_SOURCE = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def solver_source_hash() -> str:
    h = hashlib.sha256()
    for f in sorted(CFD_SOURCE.glob("*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def _file_hash(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def case_key(shape: dict, reynolds: float, cfd: dict, mesh_path: str | Path | None) -> str:
    cfd = dict(cfd)
    if mesh_path is not None:        # the mesh file decides the mesh, not the settings it was made with
        mesh = _file_hash(mesh_path)
        cfd.pop("mesh", None)
    else:
        mesh = "generated"
    blob = json.dumps({"shape": shape, "reynolds": float(reynolds), "cfd": cfd, "mesh": mesh,
                       "solver": solver_source_hash()}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


class CaseStore:
    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def path(self, key: str) -> Path:
        return self.root / f"{key}.nc"

    def get(self, key: str) -> xr.Dataset | None:
        p = self.path(key)
        if not p.exists():
            return None
        try:
            return xr.load_dataset(p)
        except Exception:   # an unreadable entry is a miss (it is rewritten when the case is solved)
            return None

    def put(self, key: str, ds: xr.Dataset) -> None:
        with atomic_path(self.path(key)) as tmp:
            ds.to_netcdf(tmp)

    def failure(self, key: str) -> str | None:
        """The reason a case failed before (a deterministic solve fails again: it is not retried)."""
        p = self.root / f"{key}.failed.json"
        return json.loads(p.read_text())["reason"] if p.exists() else None

    def put_failure(self, key: str, reason: str) -> None:
        with atomic_path(self.root / f"{key}.failed.json") as tmp:
            tmp.write_text(json.dumps({"reason": reason}) + "\n")

    def keys(self) -> set[str]:
        return {p.stem for p in self.root.glob("*.nc")}
