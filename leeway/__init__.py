"""leeway: multi-modal leeway drift forecasting (a reproducible implementation of
"Multi-modal leeway drift", see ../shared/paper)."""

__version__ = "0.1.0"
