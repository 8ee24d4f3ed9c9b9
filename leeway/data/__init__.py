"""What the pipeline learns from: the object catalogue (and, as the refactor goes on, the
observation sources, features, windows and folds).  Nothing here imports a model."""
