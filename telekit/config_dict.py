"""One way to read a YAML config and build a frozen config dataclass from it, for all of telekit.

``dataclass_from_dict(Config, data, where)`` rejects unknown keys and values of the wrong type
with a :class:`UserError` that names the source, the key's path and the valid keys, e.g.
``control.yaml: unknown key costs.world_collision.'wieght'; valid: weight, activation_m, …``.
Nested dataclass fields take nested mappings; a missing or empty block keeps the defaults.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, TypeVar

import yaml

from telekit.errors import UserError

__all__ = ["dataclass_from_dict", "read_yaml"]

T = TypeVar("T")


def dataclass_from_dict(cls: type[T], data: Any, where: str = "config", path: str = "") -> T:
    """Build ``cls`` from ``data`` (a mapping, or None for the defaults).

    Args:
        where: the source named in errors (a file path or "mapping config").
        path: the dotted key prefix of ``data`` inside the source ("costs.tracking.").
    """
    if data is None:
        return cls()
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if not isinstance(data, dict):
        raise UserError(f"{where}: {path.rstrip('.') or 'the config'} must be a mapping of "
                        f"keys {', '.join(fields)}; got {type(data).__name__}")
    kwargs = {}
    for key, value in data.items():
        if key not in fields:
            raise UserError(f"{where}: unknown key {path}{key!r}; valid: {', '.join(fields)}")
        field = fields[key]
        default = field.default_factory() if field.default_factory is not dataclasses.MISSING \
            else field.default
        kwargs[key] = _value(default, value, where, f"{path}{key}")
    return cls(**kwargs)


def _value(default: Any, value: Any, where: str, key: str) -> Any:
    """``value`` converted to the kind of ``default``, or a UserError naming ``key``."""
    if dataclasses.is_dataclass(default):
        return dataclass_from_dict(type(default), value, where, f"{key}.")
    if default is None or value is None or default is dataclasses.MISSING:
        return value
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)):
            raise UserError(f"{where}: {key}: expected a list, got {value!r}")
        return tuple(_value(default[0], v, where, key) if default else v for v in value)
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, (int, float)):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and \
            (isinstance(default, float) or float(value).is_integer())
    else:
        ok = isinstance(value, type(default))
    if not ok:
        raise UserError(f"{where}: {key}: expected {type(default).__name__}, got {value!r}")
    return type(default)(value)


def read_yaml(path: str | Path, what: str = "file") -> Any:
    """Parsed YAML of ``path``; a missing, unreadable or malformed file is a UserError naming it
    (``what`` says what the file should have been, e.g. "scene file")."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: {what} not found")
    try:
        return yaml.safe_load(path.read_text())
    except OSError as exc:
        raise UserError(f"{path}: cannot read {what} ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise UserError(f"{path}: not valid YAML ({exc})") from None
