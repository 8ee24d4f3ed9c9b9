"""Artifact I/O: self-describing netCDF with provenance, atomic writes, checked reads."""

from leeway.io.artifacts import (
    ArtifactError,
    atomic_directory,
    atomic_path,
    atomic_write_text,
    git_revision,
    provenance,
    read_dataset,
    write_dataset,
)

__all__ = [
    "ArtifactError", "atomic_directory", "atomic_path", "atomic_write_text", "git_revision",
    "provenance", "read_dataset", "write_dataset",
]
