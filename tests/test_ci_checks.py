"""The CI scripts' own logic: the lock check compares code and params, never data; the budget report
names the stages over budget."""

import sys

from conftest import REPO

sys.path.insert(0, str(REPO / ".ci"))

from budget import report, stage_name  # noqa: E402
from check_lock import compare  # noqa: E402


def lock(code_md5, data_md5, params=None):
    return {"evaluate@lake": {"deps": [{"path": "stages/evaluate.py", "md5": code_md5},
                                       {"path": "data/lake/predictions", "md5": data_md5}],
                              "params": params or {"params.yaml": {"seed": 0}}},
            "train@lake-rnn": {"deps": [], "outs": [{"path": "data/lake/predictions/rnn"}]}}


TRACKED = {"stages", "stages/evaluate.py", "data", "data/lake", "data/lake/predictions", "data/lake/predictions/.gitignore"}


def test_the_lock_check_compares_code_and_params_not_a_folder_of_outputs():
    assert compare(lock("a", "x"), lock("a", "y"), TRACKED) == []          # the predictions differ: DVC's to judge
    code = compare(lock("a", "x"), lock("b", "x"), TRACKED)
    assert len(code) == 1 and "stages/evaluate.py" in code[0]
    assert "other params" in compare(lock("a", "x"), lock("a", "x", {"params.yaml": {"seed": 1}}), TRACKED)[0]


def test_the_budget_names_the_stages_furthest_over_it():
    times = {"cfd_label --geometries g": {"seconds": 900.0, "finished_utc": "2026-12-20T12:00:00+00:00"},
             "train --dataset lake --model rnn": {"seconds": 300.0, "finished_utc": "2026-12-20T12:10:00+00:00"},
             "train --dataset lake --model tcn": {"seconds": 300.0, "finished_utc": "2026-12-20T12:20:00+00:00"},
             "ingest --out o": {"seconds": 1.0, "finished_utc": "2020-01-01T00:00:00+00:00"}}    # an older run: left out
    assert stage_name("train --dataset lake --model rnn") == "train@lake-rnn" and stage_name("ingest --out o") == "ingest"
    since = 1797760000.0        # 2026-12-20T11:46:40Z
    lines = report(times, since, repro_s=40 * 60, tests_s=200)
    text = "\n".join(lines)
    assert "| train@lake-* (2) | 600.0 | 420 | over by 180 s |" in text and "| ingest" not in text
    warn = [ln for ln in lines if ln.startswith("WARNING")]
    assert len(warn) == 1 and "40.0 min" in warn[0] and warn[0].index("cfd_label") < warn[0].index("train@lake-*")
    assert not [ln for ln in report(times, since, repro_s=20 * 60, tests_s=200) if ln.startswith("WARNING")]
