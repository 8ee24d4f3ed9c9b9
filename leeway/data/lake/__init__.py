"""The lake experiment: its instruments' log formats, a physical simulation of it, and ingest."""
