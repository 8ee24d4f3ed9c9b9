"""Stage simulate_experiment: the simulated lake campaign -> raw instrument logs + hidden truth.

One session (``experiment.sessions: 1``): the logs in the raw directory itself, as the paper's
experiment.  A campaign: one folder ``session_<kk>/`` of logs per session (session 00: the paper's)."""

from pathlib import Path

from leeway.data.catalogue import load_catalogue
from leeway.data.lake.ingest import session_dir
from leeway.data.lake.instruments import write_raw_logs
from leeway.data.lake.simulate import campaign_sessions, campaign_truth, truth_dataset
from leeway.io import atomic_directory, provenance, write_dataset
from leeway.params import load_params, params_hash
from leeway.progress import track
from leeway.stage import run_stage, stage_paths

RAW_DIR = Path("data/raw/lake")
TRUTH = Path("data/truth/lake_truth.nc")


def main() -> None:
    a = stage_paths(raw_dir=RAW_DIR, truth=TRUTH)
    p = load_params()
    objects = load_catalogue()
    sessions = campaign_sessions(p.experiment, p.instruments, objects, p.seed)
    runs = []
    used = {"seed": p.seed, "experiment": p.experiment.model_dump(), "site": p.site.model_dump(),
            "instruments": p.instruments.model_dump()}
    with atomic_directory(a.raw_dir) as tmp:
        for k, (exp, run) in enumerate(track(sessions, "simulate_experiment", unit="session",
                                             total=p.experiment.sessions)):
            runs.append((exp, run))
            out = tmp if p.experiment.sessions == 1 else tmp / session_dir(k)
            out.mkdir(exist_ok=True)
            write_raw_logs(run, objects, p.site, exp, p.instruments, p.seed, out, session=k)
    truth = truth_dataset(runs[0][1], objects) if len(runs) == 1 else campaign_truth([r for _, r in runs], objects)
    write_dataset(truth, a.truth, provenance("simulate_experiment", params_hash(used)))


if __name__ == "__main__":
    run_stage("simulate_experiment", main)
