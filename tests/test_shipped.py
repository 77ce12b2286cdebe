"""The shipped configs by name (``fdi.config.shipped``) and the build hook that puts them
in the wheel (``setup.py``)."""

from __future__ import annotations

import runpy
import shutil
from pathlib import Path

import pytest
import yaml

import fdi
from fdi.cli import sim as cli
from fdi.config import shipped
from fdi.core.errors import ConfigError

from .conftest import CONFIGS, ROOT

SHIPPED = ["kinova", "panda", "reyes_kelly", "reyes_kelly_ideal", "ur5", "z1"]


def test_a_bare_name_is_the_shipped_config_and_a_path_stays_a_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # from anywhere, not only the clone
    assert shipped.shipped_names() == SHIPPED
    cfg = fdi.load_config("reyes_kelly")
    assert cfg.name == "reyes_kelly"
    assert Path(cfg.path) == CONFIGS / "reyes_kelly.yaml"
    assert shipped.resolve_config("configs/reyes_kelly.yaml") == Path("configs/reyes_kelly.yaml")
    (tmp_path / "reyes_kelly").write_text("a file of that name wins")
    assert shipped.resolve_config("reyes_kelly") == Path("reyes_kelly")


def test_an_unknown_name_lists_the_shipped_ones():
    with pytest.raises(ConfigError) as e:
        fdi.load_config("iiwa")
    assert str(e.value) == (
        "config file not found: 'iiwa', nor a shipped config of that name (shipped: "
        "kinova, panda, reyes_kelly, reyes_kelly_ideal, ur5, z1)"
    )


def test_fdi_sims_help_names_exactly_the_shipped_configs(capsys):
    assert cli.main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    listed = text.split("a shipped config's name (", 1)[1].split(")", 1)[0]
    assert sorted(listed.split(", ")) == SHIPPED


def test_the_wheel_carries_every_config_and_urdf_with_its_layout(tmp_path):
    hook = runpy.run_path(str(ROOT / "setup.py"), run_name="not_main")  # setup() not called
    files = hook["shipped_files"](ROOT)
    inside = {str(dest) for _, dest in files}
    for name in SHIPPED:
        assert f"fdi/shipped/configs/{name}.yaml" in inside
    assert "fdi/shipped/robots/reyes_kelly.urdf" in inside
    assert "fdi/shipped/configs/campaigns/reyes_kelly_workspace.yaml" in inside
    # laid out as in the wheel, every config's relative URDF path still resolves
    for src, dest in files:
        (tmp_path / dest).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(src, tmp_path / dest)
    for path in (tmp_path / "fdi" / "shipped" / "configs").glob("*.yaml"):
        source = yaml.safe_load(path.read_text())["robot"]["source"]
        if source.endswith(".urdf"):
            assert (path.parent / source).resolve().is_file(), (path.name, source)
    cfg = fdi.load_config(tmp_path / "fdi" / "shipped" / "configs" / "reyes_kelly.yaml")
    assert cfg.robot.build().nv == 2
