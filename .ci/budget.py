"""CI: each stage's wall time of this `dvc repro` against its budget (docs/benchmarks.md, "The budget"),
and a warning line when the repro or the tests run past their limits, naming the stages furthest over
budget. A warning, not a failure: this machine's speed varies by 1.5x from hour to hour; the point is
that a change heading for CI's 90-minute landing limit is seen on the developer's own run.

    python .ci/budget.py --since EPOCH_S --repro-s SECONDS [--tests-s SECONDS]
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import re
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPRO_WARN_S, TESTS_WARN_S = 35 * 60, 5 * 60


def stage_name(key: str) -> str:
    """`windows --dataset lake` -> windows@lake, `train --dataset lake --model rnn` -> train@lake-rnn."""
    words = key.split()
    opt = lambda name: words[words.index(name) + 1] if name in words[:-1] else None
    ds, model = opt("--dataset"), opt("--model")
    return words[0] + (f"@{ds}" if ds else "") + (f"-{model}" if model else "")


def budgets(doc: Path = ROOT / "docs" / "benchmarks.md") -> list[tuple[str, float]]:
    """(stage pattern, seconds) rows of the budget table in docs/benchmarks.md."""
    text = doc.read_text()
    section = text.split("### The budget", 1)[1] if "### The budget" in text else ""
    rows = re.findall(r"^\| `([^`]+)` \| (\d+(?:\.\d+)?) \|", section, re.M)
    if not rows:
        raise SystemExit(f"{doc}: no budget table under '### The budget'")
    return [(p, float(s)) for p, s in rows]


def report(times: dict, since: float, repro_s: float, tests_s: float | None) -> list[str]:
    run = {stage_name(k): v["seconds"] for k, v in times.items()
           if datetime.fromisoformat(v["finished_utc"]).timestamp() >= since - 1}
    lines = ["| stages | this run (s) | budget (s) | |", "|---|---|---|---|"]
    over = []
    for pattern, budget in budgets():
        hit = [s for s in run if fnmatch.fnmatch(s, pattern)]
        if not hit:
            continue
        t = sum(run[s] for s in hit)
        mark = f"over by {t - budget:.0f} s" if t > budget else ""
        lines.append(f"| {pattern} ({len(hit)}) | {t:.1f} | {budget:g} | {mark} |")
        if t > budget:
            over.append((t - budget, f"{pattern} {t:.0f} s (budget {budget:g} s)"))
    lines.append(f"| dvc repro (wall) | {repro_s:.0f} | {REPRO_WARN_S} | |")
    over.sort(reverse=True)
    if repro_s > REPRO_WARN_S:
        lines.append(f"WARNING: dvc repro took {repro_s / 60:.1f} min, past the {REPRO_WARN_S / 60:g}-min warning line "
                     f"(CI does not land a .ci/run of over 90 min); furthest over budget: "
                     + ("; ".join(o for _, o in over[:4]) or "none (the time is spread over the stages)"))
    if tests_s is not None and tests_s > TESTS_WARN_S:
        lines.append(f"WARNING: the tests took {tests_s / 60:.1f} min, past the {TESTS_WARN_S / 60:g}-min budget "
                     "(pytest --durations above names the slowest)")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--since", type=float, required=True, help="POSIX s when the repro started")
    ap.add_argument("--repro-s", type=float, required=True)
    ap.add_argument("--tests-s", type=float)
    ap.add_argument("--log", default="logs/stage_times.json")
    a = ap.parse_args()
    try:
        times = json.loads(Path(a.log).read_text())
    except (OSError, ValueError):
        times = {}
    print("\n".join(report(times, a.since, a.repro_s, a.tests_s)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
