"""The network config finds the files it names like a robot config finds its world (core/paths.py).

A config copied out of the checkout, with its world and key beside it, must
work from any directory; a missing file names the key and where it looked.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from core.errors import ConfigError
from network.config import load_network_config

ROOT = Path(__file__).resolve().parents[2]


def test_files_named_by_a_copied_config_are_found_beside_it(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    shutil.copy(ROOT / "worlds" / "network" / "building.yaml", site / "hall.yaml")
    (site / "net.key").write_bytes(b"0123456789abcdef0123")
    (site / "net.yaml").write_text("world: hall.yaml\nkey_file: net.key\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    cfg = load_network_config(site / "net.yaml")
    assert Path(cfg.world) == (site / "hall.yaml").resolve()
    assert Path(cfg.key_file) == (site / "net.key").resolve()


def test_the_shipped_building_is_found_from_any_directory(tmp_path, monkeypatch):
    cfgfile = tmp_path / "net.yaml"
    cfgfile.write_text("world: worlds/network/building.yaml\n")
    monkeypatch.chdir(tmp_path)
    cfg = load_network_config(cfgfile)
    assert Path(cfg.world).samefile(ROOT / "worlds" / "network" / "building.yaml")


def test_a_missing_file_names_its_key_and_the_places_tried(tmp_path, monkeypatch):
    cfgfile = tmp_path / "net.yaml"
    cfgfile.write_text("world: nowhere.yaml\n")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match=r"world: world file 'nowhere.yaml' not found \(tried .*nowhere.yaml"):
        load_network_config(cfgfile)
    cfgfile.write_text("zenoh: {config_file: missing.json5}\n")
    with pytest.raises(ConfigError, match=r"zenoh.config_file: file 'missing.json5' not found"):
        load_network_config(cfgfile)
