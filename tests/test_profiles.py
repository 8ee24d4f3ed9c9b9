"""Profiles: `leeway profile set-args` works through DVC's own -S parser; apply validates."""

import shlex
import shutil
from pathlib import Path

import pytest
import yaml

from leeway.cli import main
from leeway.params import ParamsError, load_params, read_params_yaml
from leeway.profiles import apply_profile, flatten, merge, profile_name, set_args

ROOT = Path(__file__).resolve().parents[1]


def test_set_args_through_dvcs_override_parser_give_the_paper_profile(tmp_path, capsys, monkeypatch):
    """What `eval dvc exp run $(leeway profile set-args profiles/paper.yaml)` does to params.yaml."""
    from dvc.utils.cli_parse import to_path_overrides
    from dvc.utils.hydra import apply_overrides

    shutil.copy(ROOT / "params.yaml", tmp_path / "params.yaml")
    monkeypatch.chdir(tmp_path)
    assert main(["profile", "set-args", str(ROOT / "profiles" / "paper.yaml")]) == 0
    args = shlex.split(capsys.readouterr().out)
    assert args[0::2] == ["-S"] * (len(args) // 2)
    for path, overrides in to_path_overrides(args[1::2]).items():
        apply_overrides(path, overrides)
    p = load_params("params.yaml")                       # the params check accepts the result
    assert p.train.common.steps_per_epoch is None        # null, not the string 'None'
    profile = read_params_yaml(ROOT / "profiles" / "paper.yaml")
    assert profile_name(read_params_yaml("params.yaml"), profile) == "paper"
    assert profile_name(read_params_yaml(ROOT / "params.yaml"), profile) == "default"


def test_set_args_writes_json_values_shell_quoted():
    out = set_args({"a": {"b": None, "c": [1, 2]}, "d": True, "e": "x y"})
    assert shlex.split(out) == ["-S", "a.b=null", "-S", "a.c=[1, 2]", "-S", "d=true", "-S", 'e="x y"']


def test_apply_merges_and_validates_naming_the_key():
    base = read_params_yaml(ROOT / "params.yaml")
    lake = lambda v: {"datasets": {"lake": {"windows": {"encoder_length": v}}}}
    merged = apply_profile(base, lake(12))
    assert merged["datasets"]["lake"]["windows"]["encoder_length"] == 12
    assert base["datasets"]["lake"]["windows"]["encoder_length"] != 12
    assert merged["datasets"]["ocean"] == base["datasets"]["ocean"]            # the other dataset untouched
    with pytest.raises(ParamsError, match="datasets.lake.windows.encoder_length"):
        apply_profile(base, lake(-1), "bad.yaml")
    assert dict(flatten({"a": {"b": 1}})) == {"a.b": 1}
    assert merge({"a": 1}, {"a": {"b": 2}}) == {"a": {"b": 2}}


def test_a_key_given_twice_is_refused_with_its_line(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("seed: 1\nwindows:\n  encoder_length: 10\n  encoder_length: 12\n")
    with pytest.raises(ParamsError, match=r"p.yaml:4: .*duplicate key 'encoder_length' \(first at line 3\)"):
        load_params(f)
    f.write_text("seed: [1,\n")
    with pytest.raises(ParamsError, match=r"p.yaml:\d+: not valid YAML"):
        load_params(f)


def test_profile_apply_rewrites_params_validated(tmp_path, capsys):
    params = tmp_path / "params.yaml"
    shutil.copy(ROOT / "params.yaml", params)
    prof = tmp_path / "prof.yaml"
    prof.write_text(yaml.safe_dump({"datasets": {"lake": {"windows": {"encoder_length": 12}}}}))
    assert main(["profile", "apply", str(prof), "--params", str(params)]) == 0
    assert load_params(params).dataset("lake").windows.encoder_length == 12
    before = params.read_bytes()
    prof.write_text(yaml.safe_dump({"datasets": {"lake": {"windows": {"encoder_length": "x"}}}}))
    assert main(["profile", "apply", str(prof), "--params", str(params)]) == 1
    assert "datasets.lake.windows.encoder_length" in capsys.readouterr().err
    assert params.read_bytes() == before
