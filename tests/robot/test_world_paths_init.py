"""World paths and `robot init` (issue 14 item 2): a config works wherever it is, installed or in the checkout.

`sim.world` and `--world` follow one rule (core/paths.py): absolute as
given, else next to the config, then the current directory, then the
package's own worlds/. The end-to-end cases run the real `robot` entry point
in a fresh process from a directory outside the checkout.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import warnings
from pathlib import Path

import pytest

from core.errors import ConfigError
from robot.cli import main
from robot.config import load_config
from robot.init import PLATFORMS, config_text, target_path
from core.paths import resolve_world, shipped, world_candidates

ROOT = Path(__file__).resolve().parents[2]


def robot(argv: list[str], cwd: Path, env: dict[str, str] | None = None, isolated: bool = False,
          timeout: float = 300) -> subprocess.CompletedProcess:
    """`robot ARGV` in a fresh interpreter, run in `cwd`; `isolated` skips site (.pth files: no editable finder)."""
    cmd = [sys.executable, *(["-S"] if isolated else []), "-m", "robot.cli", *argv]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})


def test_a_relative_world_is_found_next_to_the_config_then_here_then_shipped(tmp_path, monkeypatch) -> None:
    cfg_dir, here = tmp_path / "cfg", tmp_path / "here"
    cfg_dir.mkdir(), here.mkdir()
    monkeypatch.chdir(here)
    source = cfg_dir / "bot.yaml"
    (here / "default.yaml").write_text("duration: 1\n")
    assert resolve_world("default.yaml", "sim.world", source) == here / "default.yaml"
    (cfg_dir / "default.yaml").write_text("duration: 2\n")  # next to the config wins over the current directory
    assert resolve_world("default.yaml", "sim.world", source) == cfg_dir / "default.yaml"
    # a checkout-relative path from a copied config: the shipped world of that name
    assert resolve_world("../worlds/person.yaml", "sim.world", source) == shipped("worlds") / "person.yaml"
    assert resolve_world(str(cfg_dir / "default.yaml"), "--world", source) == cfg_dir / "default.yaml"


def test_a_path_outside_a_worlds_folder_never_falls_back_to_a_shipped_world(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    tried = world_candidates("mine/default.yaml", tmp_path / "c" / "bot.yaml")
    assert tried == [tmp_path / "c" / "mine" / "default.yaml", tmp_path / "mine" / "default.yaml"]
    with pytest.raises(ConfigError) as e:
        resolve_world("mine/default.yaml", "sim.world", tmp_path / "c" / "bot.yaml")
    text = str(e.value)
    assert "sim.world: world file 'mine/default.yaml' not found" in text
    assert all(str(t) in text for t in tried)


def test_world_and_set_sim_world_resolve_alike_and_errors_name_their_key(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    copy = tmp_path / "pioneer.yaml"
    shutil.copy(ROOT / "configs" / "pioneer.yaml", copy)
    (tmp_path / "near.yaml").write_text((ROOT / "worlds" / "occlusion.yaml").read_text())
    for value in ("near.yaml", "worlds/occlusion.yaml", "../worlds/behind.yaml", "person.yaml", str(tmp_path / "near.yaml")):
        by_flag = load_config(copy).world_path(value)
        by_set = load_config(copy, [f"sim.world={value}"]).world_path()
        assert by_flag == by_set and by_flag.is_file(), value
    with pytest.raises(ConfigError, match=r"--world: world file 'nowhere\.yaml' not found \(tried "):
        load_config(copy).world_path("nowhere.yaml")
    with pytest.raises(ConfigError, match=r"sim\.world: world file 'nowhere\.yaml' not found \(tried "):
        load_config(copy, ["sim.world=nowhere.yaml"]).world_path()


def test_check_no_open_refuses_a_simulated_config_whose_world_is_missing(tmp_path, capsys) -> None:
    cfg = tmp_path / "bot.yaml"
    cfg.write_text("sim:\n  world: lost/default.yaml\n")
    assert main(["check", str(cfg), "--no-open"]) == 2
    err = capsys.readouterr().err
    assert "sim.world: world file 'lost/default.yaml' not found" in err and str(tmp_path / "lost") in err
    cfg.write_text("sim:\n  world: ../worlds/default.yaml\n")  # as a copied config says: the shipped world
    assert main(["check", str(cfg), "--no-open"]) == 0
    assert f"# world (sim.world): {shipped('worlds') / 'default.yaml'}" in capsys.readouterr().out


@pytest.mark.slow  # robot run of the whole robot (Pioneer fakes) in a subprocess
def test_a_copied_config_runs_in_simulation_from_any_directory(tmp_path) -> None:
    elsewhere = tmp_path / "home"
    elsewhere.mkdir()
    shutil.copy(ROOT / "configs" / "pioneer.yaml", elsewhere / "myrobot.yaml")
    p = robot(["run", "myrobot.yaml", "--set", "fake=true", "--duration", "5", "--no-status",
               "--summary-json", "s.json"], cwd=elsewhere)
    assert p.returncode == 0, p.stderr
    summary = json.loads((elsewhere / "s.json").read_text())
    assert summary["exit_reason"] == "duration" and summary["world"] == str(shipped("worlds") / "default.yaml")


@pytest.mark.parametrize("platform", sorted(PLATFORMS))
def test_init_writes_a_config_that_loads_and_finds_its_world_where_it_is(platform: str, tmp_path, monkeypatch,
                                                                          capsys) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["init", "bot", "--platform", platform]) == 0
    assert "wrote bot.yaml" in capsys.readouterr().out
    written = tmp_path / "bot.yaml"
    cfg = load_config(written, ["fake=true"])
    assert cfg.name == "bot" and cfg.world_path().parent == shipped("worlds")
    shipped_cfg = load_config(shipped("configs") / f"{platform}.yaml")
    assert cfg.base.type == shipped_cfg.base.type and cfg.world_path().name == Path(shipped_cfg.sim.world).name
    assert main(["check", "bot.yaml", "--no-open"]) == 0


def test_init_refuses_to_overwrite_and_keeps_a_yaml_name_as_given(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bot.yaml").write_text("# mine\n")
    assert main(["init", "bot", "--platform", "kobuki"]) == 2
    assert "bot.yaml already exists" in capsys.readouterr().err
    assert (tmp_path / "bot.yaml").read_text() == "# mine\n"
    assert main(["init", "other.yaml", "--platform", "kobuki"]) == 0 and (tmp_path / "other.yaml").is_file()
    assert not (tmp_path / "other.yaml.yaml").exists()
    assert target_path("a/b") == Path("a/b.yaml") and target_path("x.yml") == Path("x.yml")
    assert main(["init", "missing/bot", "--platform", "sim"]) == 2
    assert "the folder missing does not exist" in capsys.readouterr().err


def test_init_names_that_are_not_plain_yaml_words_are_quoted() -> None:
    import yaml

    for name in ("123", "true", "null", "my robot", "a:b"):
        text = config_text("sim", name)
        assert yaml.safe_load(text)["name"] == name


@pytest.mark.slow  # a build of the package, then the whole robot in a subprocess
def test_init_then_check_and_a_fake_run_from_an_installed_copy(tmp_path) -> None:
    """Built as a wheel lays it out (setuptools' build_py: packages and package data only), run without the checkout."""
    from setuptools.config.pyprojecttoml import apply_configuration
    from setuptools.dist import Distribution

    lib = tmp_path / "lib"
    dist = Distribution()
    dist.script_name = "setup.py"
    cwd = os.getcwd()
    try:
        os.chdir(ROOT)
        with warnings.catch_warnings():  # setuptools calls [tool.setuptools] in pyproject "beta"
            warnings.simplefilter("ignore")
            apply_configuration(dist, "pyproject.toml")
        build = dist.get_command_obj("build_py")
        build.build_lib = str(lib)
        dist.run_command("build_py")
    finally:
        os.chdir(cwd)
    assert (lib / "worlds" / "default.yaml").is_file() and (lib / "configs" / "pioneer.yaml").is_file()
    work = tmp_path / "work"
    work.mkdir()
    env = {"PYTHONPATH": os.pathsep.join([str(lib), sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])}
    p = robot(["init", "bot", "--platform", "sim"], cwd=work, env=env, isolated=True)
    assert p.returncode == 0, p.stderr
    p = robot(["check", "bot.yaml", "--no-open"], cwd=work, env=env, isolated=True)
    assert p.returncode == 0 and f"# world (sim.world): {lib / 'worlds' / 'default.yaml'}" in p.stdout, p.stderr
    p = robot(["run", "bot.yaml", "--set", "fake=true", "--duration", "2", "--no-status", "--summary-json", "s.json"],
              cwd=work, env=env, isolated=True)
    assert p.returncode == 0, p.stderr
    assert json.loads((work / "s.json").read_text())["world"] == str(lib / "worlds" / "default.yaml")
