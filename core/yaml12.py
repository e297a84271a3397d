"""A YAML reader for config and world files: the YAML 1.2 core schema, duplicate keys refused.

PyYAML implements YAML 1.1, where `on:`/`yes:`/`no:` are booleans, `1e1` is a
string and `010` is octal; a config author reading any current YAML guide
expects the 1.2 core schema (https://yaml.org/spec/1.2.2/#1032-tag-resolution):
only true/false are booleans, `1e1` is a float, `010` is ten. PyYAML also lets a
repeated key silently replace the first one, which once raised a base's max_v
from 0.3 to 2.5 unnoticed: here that is an error naming the key path and both
lines.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

from core.errors import ConfigError


class Yaml12Loader(yaml.SafeLoader):
    """SafeLoader with the YAML 1.2 core schema's implicit tags for null, bool, int and float."""


# Drop YAML 1.1's bool/int/float/null resolvers, keep the rest (merge keys, timestamps, ...).
Yaml12Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers
            if tag not in ("tag:yaml.org,2002:bool", "tag:yaml.org,2002:int",
                           "tag:yaml.org,2002:float", "tag:yaml.org,2002:null")]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}

# The regular expressions of the 1.2 core schema, table 10.3 of the spec.
_CORE = [
    ("tag:yaml.org,2002:null", r"^(?:~|null|Null|NULL|)$", list("~nN") + [""]),
    ("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", list("tTfF")),
    ("tag:yaml.org,2002:int", r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", list("-+0123456789")),
    ("tag:yaml.org,2002:float",
     r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$",
     list("-+.0123456789")),
]
for _tag, _rx, _first in _CORE:
    Yaml12Loader.add_implicit_resolver(_tag, re.compile(_rx), _first)


def _int12(loader: yaml.SafeLoader, node: yaml.Node) -> int:
    text = loader.construct_scalar(node)
    if text.startswith("0o"):
        return int(text[2:], 8)
    if text.startswith("0x"):
        return int(text[2:], 16)
    return int(text, 10)  # "010" is ten in YAML 1.2, not eight


def _float12(loader: yaml.SafeLoader, node: yaml.Node) -> float:
    text = loader.construct_scalar(node).lower()
    if text.endswith(".inf"):
        return float("-inf") if text.startswith("-") else float("inf")
    if text == ".nan":
        return float("nan")
    return float(text)


Yaml12Loader.add_constructor("tag:yaml.org,2002:int", _int12)
Yaml12Loader.add_constructor("tag:yaml.org,2002:float", _float12)


def _check_duplicates(node: yaml.Node, path: str, source: str | None) -> None:
    """Walk the composed tree; a key seen twice in one mapping is an error naming both lines."""
    if isinstance(node, yaml.MappingNode):
        seen: dict[str, int] = {}
        for key, value in node.value:
            name = key.value if isinstance(key, yaml.ScalarNode) else None
            here = f"{path}.{name}" if path else str(name)
            if name is not None and name != "<<":
                line = key.start_mark.line + 1
                if name in seen:
                    raise ConfigError(f"{here}: key given twice, on line {seen[name]} and line {line}; "
                                      "keep one (the last would silently win)", source)
                seen[name] = line
            _check_duplicates(value, here, source)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _check_duplicates(item, f"{path}[{i}]", source)


def load_yaml12(text: str, source: str | None = None) -> Any:
    """Parse one YAML document with the 1.2 core schema; duplicate keys raise `ConfigError`.

    Syntax errors propagate as `yaml.YAMLError` so the caller can add the file's name.
    """
    loader = Yaml12Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_duplicates(node, "", source)
        return loader.construct_document(node)
    finally:
        loader.dispose()
