"""The `leeway` command line: one CFD case, coefficient prediction, profiles, params."""

import json

import numpy as np
import yaml
from conftest import REPO

from leeway.cli import main


def test_cfd_run_rejects_a_bad_window(tmp_path, capsys):
    rc = main(["cfd", "run", "--shape", "circle", "--re", "100", "--t-end", "5", "--t-avg-start", "9",
               "--params", str(REPO / "params.yaml"), "--out", str(tmp_path / "x.nc")])
    assert rc == 1
    assert "t_avg_start (9.0) must be below t_end (5.0)" in capsys.readouterr().err
    assert not (tmp_path / "x.nc").exists()


def test_coefficients_predict_image_and_polygon(tmp_path, capsys):
    from PIL import Image

    from leeway.cfd.geometry import Shape, outline, rasterise
    from leeway.models.coefficients.cnn import build
    from leeway.models.coefficients.train import save_weights

    model = build("lightweight_cnn", 0, 128)
    w = tmp_path / "w.npz"
    save_weights(model, w, {"mean": np.array([1.0, 0.0], np.float32), "std": np.array([0.5, 0.2], np.float32)})
    img = tmp_path / "shape.png"
    Image.fromarray(rasterise(outline(Shape("triangle", 1.0, 10.0, 0.6)), 128, 2.5)).save(img)
    assert main(["coefficients", "predict", str(img), "--weights", str(w),
                 "--params", str(REPO / "params.yaml")]) == 0
    a = json.loads(capsys.readouterr().out)
    poly = tmp_path / "boat.yaml"
    poly.write_text(yaml.safe_dump({"silhouette_m": [[-1, -0.3], [1, 0], [-1, 0.3]]}))
    assert main(["coefficients", "predict", str(poly), "--weights", str(w),
                 "--params", str(REPO / "params.yaml")]) == 0
    b = json.loads(capsys.readouterr().out)
    assert np.isfinite([a["cd"], a["cl"], b["cd"], b["cl"]]).all()
    Image.fromarray(np.zeros((128, 128, 3), np.uint8)).save(tmp_path / "rgb.png")
    assert main(["coefficients", "predict", str(tmp_path / "rgb.png"), "--weights", str(w),
                 "--params", str(REPO / "params.yaml")]) == 1
    assert "expected a single-channel grayscale image" in capsys.readouterr().err


def test_profile_apply_validates_and_merges(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text((REPO / "params.yaml").read_text())
    assert main(["profile", "apply", str(REPO / "profiles" / "paper.yaml"), "--params", str(params)]) == 0
    merged = yaml.safe_load(params.read_text())
    assert merged["cfd"]["mach"] == 0.1 and merged["geometries"]["n"] == 179
    assert merged["ingest"]["power_law_beta"] == 0.10  # untouched sections survive
    bad = tmp_path / "bad.yaml"
    bad.write_text("cfd:\n  mach: 3.0\n")
    assert main(["profile", "apply", str(bad), "--params", str(params)]) == 1


def test_params_show_and_check(capsys):
    assert main(["params", "show"]) == 0
    assert "experiment.duration_s" in capsys.readouterr().out
    assert main(["params", "check", str(REPO / "params.yaml")]) == 0
