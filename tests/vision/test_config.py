"""Perception config: bounds and cross-field checks, in code and through core.schema."""

import pytest

from core.errors import ConfigError
from core.schema import load
from vision.config import PerceptionConfig, TargetConfig, WindowConfig
from vision.distance import TableDistanceConfig


def test_defaults_are_valid():
    c = PerceptionConfig()
    assert c.window.margin == 0.1 and c.tracker == "kalman"


def test_bounds_checked_when_built_in_code():
    with pytest.raises(ValueError, match="margin"):
        WindowConfig(margin=-1.0)
    with pytest.raises(ValueError, match="min_area"):
        TargetConfig(min_area=100, max_area=10)
    with pytest.raises(ValueError, match="max_targets"):
        PerceptionConfig(max_targets=0)


def test_yaml_section_loads_through_the_schema_loader():
    data = {"tracker": "mosse", "target": {"colours": [{"name": "ball", "space": "hsv", "centre": [12, 200, 200],
                                                         "lower": [6, 80, 80], "upper": [6, 55, 55]}],
                                              "shape": "round"},
            "distance": {"type": "table"},
            "attention": {"criterion": "largest", "persistence": 0.5}}
    c = load(PerceptionConfig, data)
    assert c.tracker == "mosse" and c.target.colours[0].space == "hsv" and c.attention.persistence == 0.5
    assert isinstance(c.distance, TableDistanceConfig) and c.type == "tracking"


def test_bad_yaml_is_named_by_path():
    with pytest.raises(ConfigError) as e:
        load(PerceptionConfig, {"window": {"margin": 5}, "tracker": "kfc", "attention": {"critrion": "x"}})
    msg = str(e.value)
    assert "window.margin" in msg and "tracker" in msg and "attention.critrion" in msg


def test_motion_circle_and_split_keys_load_and_bad_ones_are_named():
    data = {"target": {"shape": "circle", "moving": "moving", "min_moving": 0.1, "split_merged": True,
                       "circle": {"min_radius": 6, "min_roundness": 0.8}},
            "motion": {"enabled": True, "tolerance": [20, 20, 30], "ego_fraction": 0.4, "ego_stride": 2}}
    c = load(PerceptionConfig, data)
    assert c.target.shape == "circle" and c.target.circle.min_radius == 6 and c.target.split_merged
    assert c.motion.tolerance == [20, 20, 30] and c.motion.ego_fraction == 0.4 and c.motion.ego_stride == 2
    assert PerceptionConfig().motion.enabled and not PerceptionConfig().target.split_merged
    with pytest.raises(ConfigError) as e:
        load(PerceptionConfig, {"motion": {"ego_fraction": 1.5, "tolerance": [1, 2]},
                                "target": {"shape": "circel"}})
    msg = str(e.value)
    assert "motion" in msg and "target.shape" in msg
