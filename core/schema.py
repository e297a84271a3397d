"""Typed validation of YAML data into dataclasses, with every mistake named by its path.

Every layer that reads a file (robot configs, world files, driver sections)
declares plain dataclasses and calls `load(cls, data)`. The loader rejects
unknown keys (listing the valid ones), wrong types and out-of-range values,
and reports all of them at once as `path.to.key: what was wrong, what was
expected` in one `ConfigError`. It lives in drivers/, the lowest layer, so
fakes/ can validate world files the same way robot/ validates configs.

Field options go in `spec(...)`: bounds (`ge`, `gt`, `le`, `lt`), a `doc`
string (used by `describe`), and `unit`. Tagged unions: a field typed as a
`Union` of dataclasses that each have a `type: Literal["name"]` field is
resolved by the data's `type` key.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import yaml

from core.errors import ConfigError
from core.yaml12 import load_yaml12

_MISSING = dataclasses.MISSING


def field_meta(doc: str = "", unit: str = "", *, ge: float | None = None, gt: float | None = None,
               le: float | None = None, lt: float | None = None) -> dict[str, Any]:
    """The metadata the loader and `describe` read from a field: bounds, doc and unit.

    For a plain `dataclasses.field(..., metadata=field_meta(...))` where
    `spec` does not fit (every layer's config classes use one of the two, so
    the keys are spelled in one place).
    """
    return {"ge": ge, "gt": gt, "le": le, "lt": lt, "doc": doc, "unit": unit}


def spec(default: Any = _MISSING, *, default_factory: Any = _MISSING, ge: float | None = None,
         gt: float | None = None, le: float | None = None, lt: float | None = None,
         doc: str = "", unit: str = "") -> Any:
    """A dataclass field with bounds and documentation."""
    meta = field_meta(doc, unit, ge=ge, gt=gt, le=le, lt=lt)
    if default_factory is not _MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def check_bounds(obj: Any) -> None:
    """Enforce a dataclass's ge/gt/le/lt metadata when it is built in code, not through `load`.

    Called from a config class's `__post_init__`, so a bad value is refused
    however the object is made; raises ValueError, which `load` reports under
    the section's path.
    """
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            continue
        m = f.metadata or {}
        unit = f" {m['unit']}" if m.get("unit") else ""
        for key, ok, words in (("ge", v >= (m.get("ge") or 0), "at least"),
                               ("gt", v > (m.get("gt") or 0), "greater than"),
                               ("le", v <= (m.get("le") or 0), "at most"),
                               ("lt", v < (m.get("lt") or 0), "less than")):
            if m.get(key) is not None and not ok:
                raise ValueError(f"{f.name}: {v!r} is out of range, expected {words} {m[key]}{unit}")


def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if tp is type(None):
        return "null"
    if tp in (int, float, str, bool):
        return {int: "an integer", float: "a number", str: "a string", bool: "true or false"}[tp]
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp))
    if origin in (list, tuple):
        args = get_args(tp)
        if origin is tuple and args and args[-1] is not Ellipsis:
            return f"a list of {len(args)} items"
        return "a list"
    if origin is dict:
        return "a mapping"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    if tp is Path:
        return "a file path"
    return getattr(tp, "__name__", str(tp))


def _describe_value(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, str):
        return repr(v)
    return repr(v)


class _Loader:
    def __init__(self) -> None:
        self.problems: list[str] = []

    def fail(self, path: str, msg: str) -> None:
        self.problems.append(f"{path or '(top level)'}: {msg}")

    def value(self, tp: Any, v: Any, path: str, meta: dict | None = None) -> Any:
        origin = get_origin(tp)
        if tp is Any:
            return v
        if origin in (Union, types.UnionType):
            return self.union(tp, v, path)
        if origin is Literal:
            choices = get_args(tp)
            if v not in choices or isinstance(v, bool) != any(isinstance(c, bool) for c in choices if c == v):
                self.fail(path, f"got {_describe_value(v)}, expected one of " + ", ".join(repr(c) for c in choices))
                return _MISSING
            return v
        if dataclasses.is_dataclass(tp):
            return self.dataclass(tp, v, path)
        if origin is list or origin is tuple:
            return self.sequence(tp, v, path)
        if origin is dict:
            return self.mapping(tp, v, path)
        if tp is bool:
            if not isinstance(v, bool):
                self.fail(path, f"got {_describe_value(v)}, expected true or false")
                return _MISSING
            return v
        if tp is int:
            if isinstance(v, bool) or not isinstance(v, int):
                if isinstance(v, float) and v.is_integer():
                    v = int(v)
                else:
                    self.fail(path, f"got {_describe_value(v)}, expected an integer")
                    return _MISSING
            return self.bounds(v, path, meta)
        if tp is float:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                self.fail(path, f"got {_describe_value(v)}, expected a number")
                return _MISSING
            v = float(v)
            if math.isnan(v):
                self.fail(path, "got NaN, expected a number")
                return _MISSING
            return self.bounds(v, path, meta)
        if tp is str:
            if not isinstance(v, str):
                self.fail(path, f"got {_describe_value(v)}, expected a string")
                return _MISSING
            return v
        if tp is Path:
            if not isinstance(v, str) or not v:
                self.fail(path, f"got {_describe_value(v)}, expected a file path")
                return _MISSING
            return Path(v)
        raise TypeError(f"schema: unsupported field type {tp!r} at {path}")

    def bounds(self, v: float, path: str, meta: dict | None) -> Any:
        if not meta:
            return v
        unit = f" {meta['unit']}" if meta.get("unit") else ""
        checks = [("ge", lambda a, b: a >= b, "at least"), ("gt", lambda a, b: a > b, "greater than"),
                  ("le", lambda a, b: a <= b, "at most"), ("lt", lambda a, b: a < b, "less than")]
        for key, ok, words in checks:
            lim = meta.get(key)
            if lim is not None and not ok(v, lim):
                self.fail(path, f"{v!r} is out of range, expected {words} {lim}{unit}")
                return _MISSING
        return v

    def union(self, tp: Any, v: Any, path: str) -> Any:
        args = get_args(tp)
        if v is None and type(None) in args:
            return None
        members = [a for a in args if a is not type(None)]
        classes = [a for a in members if dataclasses.is_dataclass(a)]
        if classes and len(classes) == len(members) and all("type" in {f.name for f in dataclasses.fields(c)} for c in classes):
            if not isinstance(v, dict):
                self.fail(path, f"got {_describe_value(v)}, expected a mapping with a `type` key")
                return _MISSING
            names = {}
            for c in classes:
                lit = get_type_hints(c)["type"]
                for name in get_args(lit):
                    names[name] = c
            t = v.get("type")
            if t not in names:
                got = "no `type` key" if "type" not in v else f"type {_describe_value(t)}"
                self.fail(_join(path, "type"), f"{got}, expected one of " + ", ".join(repr(n) for n in names))
                return _MISSING
            return self.dataclass(names[t], v, path)
        if len(members) == 1:
            return self.value(members[0], v, path)
        # Untagged union of simple types: first one that fits without complaint wins.
        for m in members:
            trial = _Loader()
            out = trial.value(m, v, path)
            if not trial.problems:
                return out
        self.fail(path, f"got {_describe_value(v)}, expected {_type_name(tp)}")
        return _MISSING

    def sequence(self, tp: Any, v: Any, path: str) -> Any:
        origin = get_origin(tp)
        args = get_args(tp)
        if not isinstance(v, (list, tuple)):
            self.fail(path, f"got {_describe_value(v)}, expected {_type_name(tp)}")
            return _MISSING
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(v) != len(args):
                self.fail(path, f"got a list of {len(v)} items, expected {len(args)}")
                return _MISSING
            items = [self.value(a, x, _join(path, i)) for i, (a, x) in enumerate(zip(args, v))]
        else:
            item_tp = args[0] if args else Any
            items = [self.value(item_tp, x, _join(path, i)) for i, x in enumerate(v)]
        if any(x is _MISSING for x in items):
            return _MISSING
        return tuple(items) if origin is tuple else list(items)

    def mapping(self, tp: Any, v: Any, path: str) -> Any:
        if not isinstance(v, dict):
            self.fail(path, f"got {_describe_value(v)}, expected a mapping")
            return _MISSING
        kt, vt = get_args(tp) or (str, Any)
        out = {}
        for k, x in v.items():
            if kt is str and not isinstance(k, str):
                self.fail(_join(path, k), "keys must be strings")
                continue
            out[k] = self.value(vt, x, _join(path, k))
        return out

    def dataclass(self, cls: Any, v: Any, path: str) -> Any:
        if v is None:
            v = {}
        if not isinstance(v, dict):
            self.fail(path, f"got {_describe_value(v)}, expected a mapping")
            return _MISSING
        hints = get_type_hints(cls)
        fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
        for k in v:
            if k not in fields:
                near = _closest(str(k), list(fields))
                hint = f" (did you mean `{near}`?)" if near else ""
                self.fail(_join(path, k), f"unknown key{hint}, expected one of " + ", ".join(fields))
        kwargs = {}
        ok = True
        for name, f in fields.items():
            p = _join(path, name)
            if name in v:
                given = v[name]
                if (isinstance(given, dict) and dataclasses.is_dataclass(hints[name])
                        and f.default_factory is not _MISSING):
                    # a section given in part is its own default with those keys changed, not the bare
                    # class: `turn: {kd: 0.1}` keeps the turn loop's P 1.8 (the class says 1.0)
                    given = _overlay(dump(f.default_factory()), given)
                out = self.value(hints[name], given, p, dict(f.metadata) if f.metadata else None)
                if out is _MISSING:
                    ok = False
                else:
                    kwargs[name] = out
            elif f.default is _MISSING and f.default_factory is _MISSING:
                self.fail(p, f"missing, expected {_type_name(hints[name])}")
                ok = False
        if not ok or any(k not in fields for k in v):
            return _MISSING
        try:
            obj = cls(**kwargs)
        except (ValueError, TypeError) as exc:  # __post_init__ cross-field checks
            self.fail(path, str(exc))
            return _MISSING
        return obj


def _overlay(default: Any, given: dict) -> dict:
    """`given` over a field's dumped default, one level deep (a nested section is overlaid at its own level,
    and a tagged one given with another `type` must not inherit the default type's keys)."""
    return {**default, **given} if isinstance(default, dict) else given


def _closest(word: str, choices: list[str]) -> str | None:
    import difflib
    m = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return m[0] if m else None


T = typing.TypeVar("T")


def load(cls: type[T], data: Any, source: str | None = None, path: str = "") -> T:
    """Validate `data` (parsed YAML) into `cls`, or raise `ConfigError` listing every problem."""
    ld = _Loader()
    out = ld.value(cls, data, path)
    if ld.problems or out is _MISSING:
        raise ConfigError(ld.problems or [f"{path or '(top level)'}: invalid"], source)
    return out


def read_yaml(file: str | Path) -> Any:
    """Parse a YAML file, turning I/O and syntax errors into a `ConfigError` with the line."""
    p = Path(file)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ConfigError(f"file not found; check the path", str(p)) from None
    except IsADirectoryError:
        raise ConfigError("is a folder, expected a YAML file", str(p)) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"not a text file (byte {exc.start} is not UTF-8), expected a YAML file", str(p)) from None
    except OSError as exc:
        raise ConfigError(f"cannot read ({exc.strerror})", str(p)) from None
    try:
        return load_yaml12(text, str(p))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"{where}YAML syntax error: {problem}", str(p)) from None


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split `path.to.key=value` into its path and its YAML-parsed value."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected path.to.key=value")
    key, _, raw = text.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {text!r}: expected path.to.key=value")
    try:
        value = load_yaml12(raw) if raw.strip() else ""
    except (yaml.YAMLError, ConfigError):
        value = raw
    return key.split("."), value


def apply_overrides(data: Any, overrides: list[str]) -> Any:
    """Apply `--set` overrides to raw parsed data before validation (so they are checked the same way)."""
    import copy
    data = copy.deepcopy(data) if data is not None else {}
    for text in overrides:
        parts, value = parse_override(text)
        node = data
        for i, part in enumerate(parts[:-1]):
            here = ".".join(parts[: i + 1])
            if isinstance(node, list):
                try:
                    node = node[int(part)]
                except (ValueError, IndexError):
                    raise ConfigError(f"{here}: --set: no list item {part!r}") from None
                continue
            if not isinstance(node, dict):
                raise ConfigError(f"{here}: --set: not a mapping, cannot set keys below it")
            if node.get(part) is None:
                node[part] = {}
            node = node[part]
        last = parts[-1]
        if isinstance(node, list):
            try:
                node[int(last)] = value
            except (ValueError, IndexError):
                raise ConfigError(f"{'.'.join(parts)}: --set: no list item {last!r}") from None
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise ConfigError(f"{'.'.join(parts[:-1])}: --set: not a mapping")
    return data


def dump(obj: Any) -> Any:
    """A dataclass tree back to plain YAML-able data (for `robot check`)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: dump(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}
    if isinstance(obj, (list, tuple)):
        return [dump(x) for x in obj]
    if isinstance(obj, dict):
        return {k: dump(x) for k, x in obj.items()}
    if isinstance(obj, Path):
        return str(obj)
    return obj


class FieldDoc(typing.NamedTuple):
    """One documented key: the first four items are `describe`'s classic (path, type, default, doc) row."""

    path: str
    type: str
    default: Any
    doc: str
    unit: str = ""
    bounds: str = ""


def _bounds_text(meta: dict) -> str:
    words = [("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")]
    return ", ".join(f"{sym} {meta[k]}" for k, sym in words if meta.get(k) is not None)


def _tagged_members(tp: Any) -> list[tuple[str, Any]]:
    """(type name, dataclass) for a tagged union (or an Optional of one); [] for anything else."""
    if get_origin(tp) not in (Union, types.UnionType):
        return []
    members = [a for a in get_args(tp) if a is not type(None)]
    if not members or not all(dataclasses.is_dataclass(m) for m in members):
        return []
    if not all("type" in {f.name for f in dataclasses.fields(m)} for m in members):
        return []
    out = []
    for m in members:
        for name in get_args(get_type_hints(m)["type"]):
            out.append((str(name), m))
    return out


def _nested_dataclass(tp: Any) -> Any:
    """The dataclass a field holds directly or as an Optional, else None."""
    if dataclasses.is_dataclass(tp):
        return tp
    if get_origin(tp) in (Union, types.UnionType):
        members = [a for a in get_args(tp) if a is not type(None)]
        if len(members) == 1 and dataclasses.is_dataclass(members[0]):
            return members[0]
    return None


def _list_item_dataclass(tp: Any) -> Any:
    """The dataclass of a `list[X]` / `tuple[X, ...]` field's items, else None."""
    if get_origin(tp) in (list, tuple):
        args = [a for a in get_args(tp) if a is not Ellipsis]
        if len(args) == 1 and dataclasses.is_dataclass(args[0]):
            return args[0]
    return None


def describe(cls: Any, prefix: str = "", *, detail: bool = False, defaults: dict | None = None) -> list[Any]:
    """(key path, type, default, doc) rows for documenting a schema in the README.

    Nested dataclasses follow their own row with dotted paths. The members
    of a tagged union (a field whose dataclasses carry `type: Literal[...]`)
    follow as `path[type=NAME].key`, one block per type name, and the items
    of a list of dataclasses as `path[].key`, so every key a file may hold
    has a row. With `detail=True` the rows are `FieldDoc`s that also carry
    the unit and the enforced bounds, and a default built by a factory is
    shown as its value unless its keys have rows of their own. `defaults` are
    the enclosing field's factory-made values (`behaviour.pan.kp` is 0.26,
    not PidGains' bare 1.0), which the loader also fills in for keys left out.
    """
    rows: list[Any] = []
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        path = _join(prefix, f.name)
        meta = dict(f.metadata or {})
        nested = _nested_dataclass(tp)
        tagged = _tagged_members(tp)
        items = _list_item_dataclass(tp)
        if f.default is not _MISSING:
            default = dump(f.default)
        elif f.default_factory is _MISSING:
            default = "(required)"
        elif detail and nested is None and not tagged:
            default = dump(f.default_factory())
        else:
            default = "(see below)"
        if defaults is not None and f.name in defaults and not isinstance(defaults[f.name], dict):
            default = defaults[f.name]
        type_text = _type_name(tp)
        if detail and tagged:
            type_text = "a mapping with `type`: " + ", ".join(repr(n) for n, _ in tagged)
            made = f.default if f.default is not _MISSING else (
                f.default_factory() if f.default_factory is not _MISSING else _MISSING)
            if made is None:
                default = None
            elif made is not _MISSING:
                default = {"type": made.type}
        if detail:
            rows.append(FieldDoc(path, type_text, default, meta.get("doc", ""),
                                 meta.get("unit", "") or "", _bounds_text(meta)))
        else:
            rows.append((path, _type_name(tp), default, meta.get("doc", "")))
        if tagged:
            for name, member in tagged:
                rows.extend(describe(member, f"{path}[type={name}]", detail=detail))
        elif nested is not None:
            made = (dump(f.default_factory()) if dataclasses.is_dataclass(tp) and f.default_factory is not _MISSING
                    else defaults.get(f.name) if defaults is not None else None)
            rows.extend(describe(nested, path, detail=detail, defaults=made if isinstance(made, dict) else None))
        elif items is not None:
            rows.extend(describe(items, f"{path}[]", detail=detail))
    return rows
