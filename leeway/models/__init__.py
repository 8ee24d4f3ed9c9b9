"""What forecasts: the coefficient CNNs (:mod:`leeway.models.coefficients`), the paper's drift models
(:mod:`leeway.models.drift`), the baselines every learned model is reported beside
(:mod:`leeway.models.baselines`) and OpenDrift's Leeway (:mod:`leeway.models.opendrift_leeway`)."""
