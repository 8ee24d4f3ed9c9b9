"""Running a pipeline stage: one clear message and a non-zero exit for a user's error."""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Callable
from datetime import UTC

from leeway.errors import USER_ERRORS
from leeway.runtime import configure_process

log = logging.getLogger("leeway")


def run_stage(name: str, main: Callable[[], None]) -> None:
    """Run ``main``; report user errors as ``leeway <name>: error: ...`` and exit 1."""
    configure_process()
    t0 = time.perf_counter()
    try:
        main()
    except USER_ERRORS as exc:
        print(f"leeway {name}: error: {exc}", file=sys.stderr)
        stage = os.environ.get("DVC_STAGE")      # run by dvc repro (DVC sets it: e.g. ingest@ocean), not by hand
        if stage:
            print(f"leeway {name}: DVC removed this stage's previous outputs before running it; "
                  f"`dvc checkout {stage}` restores them from the cache", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print(f"leeway {name}: interrupted; outputs are written atomically, so none of this run's is in place",
              file=sys.stderr)
        sys.exit(130)
    except OSError as exc:                       # a full disk, a read-only or missing folder: one line
        import errno

        if exc.errno not in (errno.ENOSPC, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOENT, errno.EDQUOT):
            raise
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"leeway {name}: error: {exc.strerror}{where}; nothing of this run was kept", file=sys.stderr)
        sys.exit(1)
    except RuntimeError as exc:                  # netCDF's HDF layer reports a full disk this way
        if "HDF error" not in str(exc) and "NetCDF" not in str(exc):
            raise
        import shutil

        free = shutil.disk_usage(".").free / 2 ** 20
        print(f"leeway {name}: error: writing a netCDF file failed ({exc}; {free:.0f} MiB free on this disk); "
              "nothing of this run was kept", file=sys.stderr)
        sys.exit(1)
    seconds = time.perf_counter() - t0
    log.info("%s finished in %.1f s", name, seconds)
    record_time(" ".join([name] + [a for a in sys.argv[1:]]), seconds)


TIMES = "logs/stage_times.json"


def stage_paths(argv: list[str] | None = None, **defaults):
    """The paths of a stage from its command line (``--name PATH``; dvc.yaml passes them), each
    defaulting to the pipeline's usual place."""
    import argparse
    from pathlib import Path

    ap = argparse.ArgumentParser()
    for name, default in defaults.items():
        ap.add_argument(f"--{name.replace('_', '-')}", dest=name, type=Path, default=Path(default))
    return ap.parse_args(argv)


def stage_times_table(path: str = TIMES) -> str:
    """Markdown table of the latest wall time of every stage run recorded on this machine."""
    import json
    from pathlib import Path

    try:
        times = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return f"No stage times recorded on this machine ({path})."
    out = ["| Stage | Wall time (s) | Finished (UTC) |", "|---|---|---|"]
    for k in sorted(times, key=lambda k: times[k]["finished_utc"]):
        out.append(f"| {k} | {times[k]['seconds']:.1f} | {times[k]['finished_utc']} |")
    total = sum(t["seconds"] for t in times.values())
    out += ["", f"Sum: {total / 60:.1f} min (the latest run of each stage, not necessarily one `dvc repro`)."]
    return "\n".join(out)


def record_time(key: str, seconds: float, path: str = TIMES) -> None:
    """Keep the latest wall time of every stage run (a local log, read by reports/README.md;
    not a pipeline artifact, so it never invalidates a stage)."""
    import json
    from datetime import datetime
    from pathlib import Path

    from leeway.io import atomic_write_text

    f = Path(path)
    try:
        times = json.loads(f.read_text()) if f.exists() else {}
    except ValueError:
        times = {}
    times[key] = {"seconds": round(seconds, 1), "finished_utc": datetime.now(UTC).isoformat(timespec="seconds")}
    atomic_write_text(f, json.dumps(times, indent=1, sort_keys=True) + "\n")
