"""docs/api.md's Python example runs as written (from the repository root's data), so it cannot rot."""

import os
import re

from conftest import REPO


def test_the_api_page_example_runs(tmp_path, monkeypatch):
    text = (REPO / "docs" / "api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "docs/api.md has no Python example"
    monkeypatch.chdir(tmp_path)
    os.symlink(REPO / "data", tmp_path / "data")
    scope: dict = {}
    exec(compile(blocks[0], "docs/api.md", "exec"), scope)
    for name in ("raft_chart.png", "raft.nc", "raft.geojson", "raft.kml", "raft.gpx"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert sorted(p.name for p in (tmp_path / "forecast_raft_py").iterdir()) == sorted(
        f"forecast{e}" for e in (".nc", ".geojson", ".kml", ".gpx", ".png"))
    assert scope["result"].counts()["active"] + scope["result"].counts()["stranded"] <= 500
