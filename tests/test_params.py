import pytest
import yaml
from conftest import REPO

from leeway.params import Params, ParamsError, describe, load_params, params_hash
from leeway.profiles import merge


def write(tmp_path, text):
    """A params file: the committed params.yaml with ``text`` laid over it (``text`` as is when it
    is not a YAML mapping, for the syntax cases)."""
    path = tmp_path / "params.yaml"
    try:
        over = yaml.safe_load(text)
    except yaml.YAMLError:
        over = None
    if isinstance(over, dict):
        text = yaml.safe_dump(merge(yaml.safe_load((REPO / "params.yaml").read_text()), over), sort_keys=False)
    path.write_text(text)
    return path


def test_committed_params_file_is_valid_and_complete():
    p = load_params(REPO / "params.yaml")
    assert p.ingest.power_law_beta == 0.10
    assert p.instruments.anemometer_height_m == pytest.approx(2.0066)
    # every declared knob is spelled out in the committed file, so DVC tracks each one
    import yaml
    raw = yaml.safe_load((REPO / "params.yaml").read_text())
    for key, *_ in describe():
        node = raw
        for part in key.split("."):
            assert part in node, f"params.yaml lacks {key}"
            node = node[part]


def test_bad_value_names_key_value_and_expectation(tmp_path):
    path = write(tmp_path, "experiment:\n  duration_s: -5\n")
    with pytest.raises(ParamsError) as err:
        load_params(path)
    msg = str(err.value)
    assert "experiment.duration_s" in msg and "-5" in msg and "greater than 60" in msg
    assert "[s]" in msg  # units of the knob
    assert str(path) in msg


def test_wrong_type_and_unknown_key(tmp_path):
    with pytest.raises(ParamsError, match=r"ingest.max_gap_s = 'soon'.*number"):
        load_params(write(tmp_path, "ingest:\n  max_gap_s: soon\n"))
    with pytest.raises(ParamsError, match=r"ingest.max_gapp_s: unknown key"):
        load_params(write(tmp_path, "ingest:\n  max_gapp_s: 3\n"))


def test_cross_field_ranges(tmp_path):
    with pytest.raises(ParamsError, match="wind_speed_min_mps .* must be below wind_speed_max_mps"):
        load_params(write(tmp_path, "experiment:\n  wind_speed_min_mps: 3.0\n  wind_speed_max_mps: 2.0\n"))
    with pytest.raises(ParamsError, match="wind_direction_reference"):
        load_params(write(tmp_path, "ingest:\n  wind_direction_reference: grid\n"))
    with pytest.raises(ParamsError, match="datasets.lake.folds = .*purge_km purges .* it needs rule leave_type_out"):
        load_params(write(tmp_path, "datasets:\n  lake:\n    folds:\n      purge_km: 50.0\n"))


def test_not_yaml_and_not_a_mapping(tmp_path):
    with pytest.raises(ParamsError, match="not valid YAML"):
        load_params(write(tmp_path, "a: [1,\n"))
    with pytest.raises(ParamsError, match="mapping"):
        load_params(write(tmp_path, "- 1\n- 2\n"))


def test_params_hash_tracks_values():
    a, b = Params(), Params.model_validate({"seed": 1})
    assert params_hash(a) == params_hash(Params())
    assert params_hash(a) != params_hash(b)


def test_every_knob_has_help_and_units():
    rows = describe()
    assert len(rows) > 40
    assert all(help_ for _, _, _, help_ in rows)
    units = {k: u for k, _, u, _ in rows}
    assert units["experiment.duration_s"] == "s" and units["site.origin_lat_deg"] == "deg"


def test_validation_cases_may_be_steady_only_but_not_none(tmp_path):
    from leeway.params import ParamsError

    ok = load_params(write(tmp_path, "cfd_validate:\n  reynolds: []\n"))
    assert ok.cfd_validate.reynolds == [] and ok.cfd_validate.label_mesh_reynolds == [20.0, 40.0]
    with pytest.raises(ParamsError, match="nothing to validate"):
        load_params(write(tmp_path, "cfd_validate:\n  reynolds: []\n  label_mesh_reynolds: []\n"))
    with pytest.raises(ParamsError, match="positive"):
        load_params(write(tmp_path, "cfd_validate:\n  reynolds: [-100]\n"))


def test_split_studies_train_the_named_networks_only(tmp_path):
    p = load_params(write(tmp_path, "datasets:\n  lake:\n    folds:\n      ablation_models: [tcn]\n"))
    lake = p.dataset("lake")
    assert lake.trains("tcn", "paper_random") and not lake.trains("rnn", "paper_random")
    assert lake.trains("curve_fit", "paper_purged")          # the study's ratio base always runs
    assert lake.trains("leeway_fit", "paper_random") and lake.trains("opendrift_leeway", "paper_purged")
    assert lake.trains("rnn", "paper") and lake.trains("rnn", "forecast")
    everyone = load_params(write(tmp_path, "datasets:\n  lake:\n    folds:\n      ablation_models: []\n"))
    assert everyone.dataset("lake").trains("rnn", "paper_random")
    with pytest.raises(ParamsError, match=r"datasets.lake.folds.ablation_models = \['lstm'\]: each must be a network of \['rnn'"):
        load_params(write(tmp_path, "datasets:\n  lake:\n    folds:\n      ablation_models: [lstm]\n"))
    # a network the split studies name but train.common.models leaves out is simply not trained
    load_params(write(tmp_path, "train:\n  common:\n    models: [curve_fit]\n"))


def test_the_root_stage_refuses_a_misspelt_key_and_writes_the_same_bytes_for_any_valid_file(tmp_path):
    """stages/check_params.py (every stage of dvc.yaml depends on its output): a misspelt key is
    refused by name and nothing is written; two different valid files give the same bytes, so a
    params change re-runs only the stages that read the changed key."""
    import subprocess
    import sys

    root = REPO
    text = (root / "params.yaml").read_text()
    run = lambda params, out: subprocess.run([sys.executable, str(root / "stages" / "check_params.py"), "--params",
                                              str(params), "--out", str(out)], cwd=root, capture_output=True,
                                             text=True)
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("\n      kind: trajectories\n", "\n      kind: trajectories\n      grid_phse: 0.5\n", 1))
    r = run(bad, tmp_path / "bad.checked")
    assert r.returncode == 1 and "datasets.ocean.source.grid_phse: unknown key" in r.stderr
    assert not (tmp_path / "bad.checked").exists()
    other = tmp_path / "other.yaml"
    other.write_text(text.replace("\n  members: 100\n", "\n  members: 120\n", 1))
    assert other.read_text() != text
    assert run(root / "params.yaml", tmp_path / "a").returncode == 0 and run(other, tmp_path / "b").returncode == 0
    assert (tmp_path / "a").read_bytes() == (tmp_path / "b").read_bytes()


def test_a_datasets_training_budget_overrides_train_common_and_null_falls_back(tmp_path):
    from leeway.models.drift.train import TrainConfig
    p = load_params(write(tmp_path, "train:\n  common: {max_epochs: 25, patience: 5}\n"
                                    "datasets:\n  ocean:\n    training: {max_epochs: 40, patience: null}\n"))
    assert p.datasets["ocean"].budget(p.train.common) == (40, 5)
    assert p.datasets["lake"].budget(p.train.common) == (25, 5)       # the lake's are null: train.common's
    cfg = TrainConfig.from_params(p, "tcn", dataset="ocean")
    assert (cfg.max_epochs, cfg.patience) == (40, 5)
    assert TrainConfig.from_params(p, "tcn").max_epochs == 25
    with pytest.raises(ParamsError, match=r"datasets\.ocean\.training\.max_epochs"):
        load_params(write(tmp_path, "datasets:\n  ocean:\n    training: {max_epochs: 0}\n"))
