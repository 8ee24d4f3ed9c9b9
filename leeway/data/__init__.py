"""What the pipeline learns from: the object catalogue, the readers of every raw format
(:mod:`leeway.data.readers`), the sources' ingests into the observations contract
(:mod:`leeway.data.lake`, :mod:`leeway.data.drifters`), the forcing fields, the Table I features,
the text embeddings, and the windows with their folds.  Nothing here imports a model."""
