"""One ``from_dict`` for every config dataclass of the package.

Each concept (lattice, features, model, training, forecasting, statistics, report,
benchmark) has a small frozen dataclass; :func:`parse_config` turns a YAML/JSON
mapping into it, with errors that name the key path (``"ablations.lr_small.learning_rate:
expected a finite number, got 'fast'"``), so a typo never silently runs a default.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, Mapping, TypeVar

__all__ = ["ConfigError", "check", "parse_config"]

T = TypeVar("T")


class ConfigError(ValueError):
    """A bad value for one field; ``key`` names the field (no key path yet)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message


def _coerce(value: Any, annotation: Any, key: str) -> Any:
    """Convert a YAML/JSON value to the field's annotated type (lists become tuples).

    Booleans are rejected where a number is expected: YAML reads ``yes`` as True and
    ``True == 1`` would otherwise pass as an integer.
    """
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(annotation)
        if value is None and type(None) in options:
            return None
        (inner,) = [o for o in options if o is not type(None)]
        return _coerce(value, inner, key)
    if annotation is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, f"expected true/false, got {value!r}")
        return value
    if origin is tuple:
        (item_type, _ellipsis) = typing.get_args(annotation)
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise ConfigError(key, f"expected a list, got {value!r}")
        return tuple(_coerce(v, item_type, f"{key}[{i}]") for i, v in enumerate(value))
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, f"expected an integer, got {value!r}")
        return value
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(key, f"expected a finite number, got {value!r}")
        return float(value)
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(key, f"expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config field type {annotation!r} for {key}")  # programming error


def parse_config(cls: type[T], d: Mapping[str, Any] | None, where: str) -> T:
    """Build the frozen config dataclass ``cls`` from mapping ``d``.

    Unknown keys, values of the wrong type and values the class's checks reject
    (:func:`check` in ``__post_init__``) all raise ``ValueError`` of the form
    ``"{where}.{key}: ..."``; any other ``ValueError`` of the constructor is
    prefixed with ``where``. Missing keys take the field defaults.
    """
    if d is None:
        d = {}
    if not isinstance(d, Mapping):
        raise ValueError(f"{where}: expected a mapping, got {type(d).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise ValueError(f"{where}.{unknown[0]}: unknown key; allowed: {sorted(names)}")
    try:
        kwargs = {k: _coerce(v, hints[k], k) for k, v in d.items()}
        return cls(**kwargs)
    except ConfigError as err:
        raise ValueError(f"{where}.{err.key}: {err.message}") from None
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None


def check(condition: bool, key: str, message: str) -> None:
    """Raise :class:`ConfigError` for ``key`` unless ``condition`` holds (used by ``validate``)."""
    if not condition:
        raise ConfigError(key, message)
