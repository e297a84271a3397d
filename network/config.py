"""configs/network/building.yaml: the camera network's own config, validated like every config (keys in docs/readme/network.md)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from core.errors import ConfigError
from core.paths import resolve_beside, resolve_world
from core.schema import apply_overrides, load, read_yaml, spec


@dataclass(frozen=True)
class ZenohSection:
    mode: Literal["peer", "client"] = spec("peer", doc="Zenoh session mode: peer (default) or client (through a router)")
    host: str = spec("127.0.0.1", doc="address the agents listen on; 127.0.0.1 keeps the network on this machine")
    base_port: int = spec(7460, ge=1024, le=65000, doc="agent i listens on base_port + i (the world on base_port - 1)")
    router: str | None = spec(None, doc="a Zenoh router's endpoint (tcp/HOST:PORT or tls/HOST:PORT) joining sites")
    config_file: str | None = spec(None, doc="a Zenoh JSON5 config merged over these keys (TLS, access control)")


@dataclass(frozen=True)
class CameraEntry:
    name: str = spec(doc="agent name (a world file camera's name in simulation)")
    source: str = spec("sim", doc="sim (rendered from the world), a V4L2 device (/dev/video0) or an RTSP URL")
    width: int = spec(640, ge=64, le=4096, doc="frame width", unit="px")
    height: int = spec(480, ge=48, le=4096, doc="frame height", unit="px")


@dataclass(frozen=True)
class NetworkConfig:
    name: str = spec("building", doc="network name: the root of every key expression")
    key_file: str | None = spec(None, doc="file holding the network's shared signing key; null: unsigned")
    world: str = spec("worlds/network/building.yaml", doc="the simulated building (cameras with source: sim)")
    fps: float = spec(10.0, gt=0.0, le=60.0, doc="frames per second of simulated time", unit="Hz")
    persistence: int = spec(10, ge=0, le=100, doc="frames a marker pattern must last before it is a robot")
    cameras: tuple[CameraEntry, ...] = spec((), doc="the agents; empty: every camera of the world file, simulated")
    zenoh: ZenohSection = spec(default_factory=ZenohSection, doc="transport")


def load_network_config(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> NetworkConfig:
    """The config with the files it names made absolute, by the same rule as a robot config's world.

    Why: the agents are started from wherever the user stands; a config copied
    out of the checkout with its files beside it must still find them
    (core/paths.py: next to the config, the current directory, the shipped worlds).
    """
    data = apply_overrides(read_yaml(path), list(overrides))
    cfg = load(NetworkConfig, data or {}, source=str(path))
    cfg = replace(cfg, world=str(resolve_world(cfg.world, "world", path).resolve()))
    if cfg.key_file is not None:
        cfg = replace(cfg, key_file=str(resolve_beside(cfg.key_file, "key_file", path).resolve()))
    if cfg.zenoh.config_file is not None:
        z = replace(cfg.zenoh, config_file=str(resolve_beside(cfg.zenoh.config_file, "zenoh.config_file", path).resolve()))
        cfg = replace(cfg, zenoh=z)
    return cfg


def read_key(cfg: NetworkConfig, base: Path) -> bytes | None:
    if cfg.key_file is None:
        return None
    p = (base / cfg.key_file) if not Path(cfg.key_file).is_absolute() else Path(cfg.key_file)
    try:
        key = p.read_bytes().strip()
    except OSError as e:
        raise ConfigError(f"key_file: cannot read {p}: {e.strerror}") from None
    if len(key) < 16:
        raise ConfigError(f"key_file: {p} holds {len(key)} bytes, expected at least 16")
    return key
