"""Reading and writing pipeline artifacts.

Conventions (DESIGN.md): every data variable and coordinate of an artifact carries
``units`` and ``long_name``; every dataset carries provenance (``params_hash``,
``leeway_version``, ``stage``; ``git_revision`` only outside the pipeline, see
:func:`provenance`).  Writes go to a temporary file in the target directory and are renamed
into place with the user's umask, so a failed stage never leaves a half-written artifact behind.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterable, Iterator
from functools import lru_cache
from glob import escape as glob_escape
from pathlib import Path

import numpy as np
import xarray as xr

from leeway import __version__
from leeway.errors import ArtifactError


@lru_cache(maxsize=1)
def git_revision() -> str:
    """The git revision of the working tree (``-dirty`` if modified), or ``unknown``."""
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                             check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return rev + ("-dirty" if dirty else "")


def provenance(stage: str, params_hash: str, revision: bool = False) -> dict[str, str]:
    """Provenance attributes for an artifact written by ``stage``.

    Pipeline artifacts carry no git revision (``revision=False``): it would change the bytes of
    identical data after every commit, and DVC would then re-run everything downstream (no early
    cut-off). Their code version is in ``dvc.lock``, which records the hash of every code file a
    stage depends on. Files written outside the pipeline (``leeway cfd run``) embed the revision.
    """
    attrs = {"stage": stage, "params_hash": params_hash, "leeway_version": __version__}
    if revision:
        attrs["git_revision"] = git_revision()
    return attrs


def _remove_stale(path: Path) -> None:
    """Temporaries an earlier, killed write of ``path`` left beside it (``.<name>.*.tmp``, and
    ``.<name>.*`` folders of atomic_directory): only a stage writes its own outputs, so none is live."""
    for old in path.parent.glob(f".{glob_escape(path.name)}.*"):
        if old.is_dir():
            shutil.rmtree(old, ignore_errors=True)
        elif old.name.endswith(".tmp"):
            old.unlink(missing_ok=True)


def _umask() -> int:
    """The process umask, read without changing it (Linux's /proc; else set and restore it)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        tmp_path.chmod(0o666 & ~_umask())   # mkstemp made it 0600; give it the user's usual mode
        os.replace(tmp_path, path)
    finally:
        tmp_path.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_directory(path: str | Path) -> Iterator[Path]:
    """Yield an empty temporary directory; it replaces ``path`` only on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(path)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        yield tmp
        tmp.chmod(0o777 & ~_umask())
        old = None
        if path.exists():
            old = path.with_name(f".{path.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(path, old)
        os.replace(tmp, path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write a text file atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _check_described(ds: xr.Dataset) -> None:
    missing = [f"{name} ({attr})" for name in [*ds.data_vars, *ds.coords]
               for attr in ("units", "long_name") if attr not in ds[name].attrs]
    if missing:
        raise ArtifactError("every variable needs units and long_name; missing: " + ", ".join(missing))


def write_dataset(ds: xr.Dataset, path: str | Path, attrs: dict[str, str]) -> None:
    """Write ``ds`` to netCDF atomically with provenance ``attrs`` (see :func:`provenance`).

    Raises :class:`ArtifactError` if a variable lacks ``units``/``long_name`` or holds
    non-finite floats where the dataset does not allow them (``allow_nan`` attribute).
    """
    _check_described(ds)
    for name, var in ds.data_vars.items():
        if np.issubdtype(var.dtype, np.floating) and not var.attrs.get("allow_nan", False):
            if not np.isfinite(var.values).all():
                raise ArtifactError(f"{path}: variable {name!r} holds NaN/Inf")
    out = ds.copy()
    out.attrs = {**ds.attrs, **attrs}
    for name in out.data_vars:
        out[name].attrs.pop("allow_nan", None)
    encoding = {name: {"zlib": True, "complevel": 4} for name in out.data_vars
                if out[name].dtype.kind in "fiu"}
    with atomic_path(path) as tmp:
        out.to_netcdf(tmp, engine="netcdf4", encoding=encoding)


def read_dataset(path: str | Path, variables: Iterable[str] = (),
                 dims: Iterable[str] = (), only: bool = False) -> xr.Dataset:
    """Load an artifact into memory and check it has ``variables`` and ``dims``; ``only``: load
    those variables alone (and their coordinates, and the attributes).

    Raises :class:`ArtifactError` naming the file and everything that is missing.
    """
    path = Path(path)
    variables = list(variables)
    if not path.is_file():
        raise ArtifactError(f"{path}: artifact not found (run the stage that writes it: `dvc repro`)")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            if only and all(v in ds.variables for v in variables):
                ds = ds[variables]
            ds = ds.load()
    except (OSError, ValueError) as exc:
        raise ArtifactError(f"{path}: not a readable netCDF file: {exc}") from None
    missing_vars = [v for v in variables if v not in ds.variables]
    missing_dims = [d for d in dims if d not in ds.dims]
    if missing_vars or missing_dims:
        parts = []
        if missing_vars:
            parts.append("variables " + ", ".join(missing_vars))
        if missing_dims:
            parts.append("dimensions " + ", ".join(missing_dims))
        raise ArtifactError(f"{path}: missing {' and '.join(parts)} "
                            f"(has variables {sorted(map(str, ds.variables))}, dims {sorted(map(str, ds.dims))})")
    return ds
