"""Every error that is the user's to fix, in one leaf module (it imports nothing of leeway).

Library code raises these; entry points (``leeway.stage.run_stage``, ``leeway.cli.main``) catch
:class:`LeewayError` and print one line naming the file, line, key or value and what was expected.
Each class also derives from the builtin that describes it, so ``except ValueError`` still works.
"""

from __future__ import annotations

from pathlib import Path


class LeewayError(Exception):
    """Base of every user-facing error: the message is the whole explanation, no traceback."""


class ParamsError(LeewayError, ValueError):
    """A params file that cannot be used; the message names key, value and expectation."""


class LogError(LeewayError, ValueError):
    """A raw log that cannot be ingested; the message names file, line and problem."""

    MAX_PROBLEM = 300   # characters: a 4 KiB line of NULs must not become a 16 KB message

    def __init__(self, path: str | Path, line: int | None, problem: str):
        where = f"{path}" if line is None else f"{path}:{line}"
        if len(problem) > self.MAX_PROBLEM:
            problem = problem[:self.MAX_PROBLEM] + f"... ({len(problem) - self.MAX_PROBLEM} more characters)"
        super().__init__(f"{where}: {problem}")
        self.path, self.line, self.problem = str(path), line, problem


class ArtifactError(LeewayError, ValueError):
    """An artifact that is missing, malformed, or lacks what a stage expects."""


class MeshError(LeewayError, RuntimeError):
    """gmsh could not mesh a geometry, or the mesh file is unusable."""


class ImageError(LeewayError, ValueError):
    """An image the CNN cannot use (wrong size, colour, empty)."""


class DivergenceError(LeewayError, RuntimeError):
    """A numerical solve or a training run that produced NaN/Inf (the CFD solver and the trainers)."""


class EmbeddingModelError(LeewayError, RuntimeError):
    """The sentence-transformer model files are missing or unusable."""


class Float64Error(LeewayError, RuntimeError):
    """float64 was asked for but JAX runs in float32 (entry points enable x64, the library never does)."""


class UsageError(LeewayError, ValueError):
    """A command-line option that cannot be used; the message names the option."""


USER_ERRORS = (LeewayError,)
