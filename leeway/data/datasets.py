"""Where a dataset's artifacts live: every dataset of ``params.yaml`` (``datasets.<name>``) gets
the same layout, so one stage definition serves them all (``dvc.yaml``: one windows, train,
baselines and evaluate definition, run per dataset)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class DatasetPaths:
    name: str

    @property
    def observations(self) -> Path:
        """The observations contract (:mod:`leeway.data.observations`), written by the source's ingest."""
        return Path("data") / self.name / "observations.nc"

    @property
    def windows(self) -> Path:
        return Path("data") / self.name / "windows"

    @property
    def models(self) -> Path:
        return Path("data") / self.name / "models"

    @property
    def predictions(self) -> Path:
        """The learned models' test forecasts, one folder per model."""
        return Path("data") / self.name / "predictions"

    @property
    def baselines(self) -> Path:
        """The baselines' test forecasts, one folder per baseline."""
        return Path("data") / self.name / "baselines"

    @property
    def reports(self) -> Path:
        return Path("reports") / self.name

    @property
    def figures(self) -> Path:
        return Path("reports") / "figures" / self.name
