"""One ``from_dict`` for every config dataclass of the package.

Each concept (lattice, features, model, training, forecasting, statistics, report,
benchmark, dataset) has a small frozen dataclass; :func:`parse_config` turns a
YAML/JSON mapping into it, with errors that name the key path
(``"ablations.lr_small.learning_rate: expected a finite number, got 'fast'"``,
``"datasets.eth_ucy.files[3].sha256: expected 64 hex digits, got 'abc'"``), so a
typo never silently runs a default.

Field annotations it understands: ``bool``, ``int``, ``float``, ``str``,
``Literal[...]`` (one of the listed values), ``X | None``, a union of plain types and
literals (``str | int``, ``float | Literal["fit"]``: the first that fits), ``tuple[X, ...]`` (from a list),
``dict[str, X]`` (from a mapping), a nested config dataclass (from a mapping),
and a union of config dataclasses told apart by their ``kind: Literal[...]``
field (``kind: leave_out`` picks the class whose ``kind`` allows it). Any of these
nest: ``dict[str, tuple[Entry, ...]]`` works.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, Mapping, TypeVar

__all__ = ["ConfigError", "check", "parse_config"]

T = TypeVar("T")

_EXPECTED = {bool: "true/false", int: "an integer", float: "a finite number", str: "a string"}
"""How an error message names each plain type."""


class ConfigError(ValueError):
    """A bad value at ``key``, a dotted key path relative to the mapping being parsed
    (``""`` = the mapping itself); :func:`parse_config` prefixes its ``where``."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key
        self.message = message


def _join(prefix: str, key: str) -> str:
    return ".".join(p for p in (prefix, key) if p)


def _plain(value: Any, annotation: type, key: str) -> Any:
    """A ``bool``/``int``/``float``/``str`` value. Booleans are rejected where a number is
    expected: YAML reads ``yes`` as True and ``True == 1`` would otherwise pass as an integer."""
    fits = {
        bool: isinstance(value, bool),
        int: isinstance(value, int) and not isinstance(value, bool),
        float: (isinstance(value, (int, float)) and not isinstance(value, bool)
                and math.isfinite(value)),
        str: isinstance(value, str),
    }[annotation]
    if not fits:
        raise ConfigError(key, f"expected {_EXPECTED[annotation]}, got {value!r}")
    return float(value) if annotation is float else value


def _tagged(value: Any, options: list[type], key: str) -> Any:
    """A mapping parsed into the config dataclass whose ``kind`` Literal allows ``value['kind']``."""
    by_kind = {tag: cls for cls in options for tag in typing.get_args(typing.get_type_hints(cls)["kind"])}
    kinds = ", ".join(by_kind)
    if not isinstance(value, Mapping):
        raise ConfigError(key, f"expected a mapping with kind ({kinds}), got {value!r}")
    if "kind" not in value:
        raise ConfigError(_join(key, "kind"), f"required key is missing; one of {kinds}")
    if value["kind"] not in by_kind:
        raise ConfigError(_join(key, "kind"), f"expected one of {kinds}, got {value['kind']!r}")
    return _build(by_kind[value["kind"]], value, key)


def _union(value: Any, options: tuple, key: str) -> Any:
    if value is None and type(None) in options:
        return None
    options = [o for o in options if o is not type(None)]
    if len(options) == 1:
        return _coerce(value, options[0], key)
    if all(dataclasses.is_dataclass(o) for o in options):
        return _tagged(value, options, key)
    for option in options:  # plain types and literals: the first that fits
        try:
            return _coerce(value, option, key)
        except ConfigError:
            continue
    raise ConfigError(key, f"expected {' or '.join(map(_expected, options))}, got {value!r}")


def _expected(annotation: Any) -> str:
    """How an error message names a plain type or a ``Literal``'s values."""
    if typing.get_origin(annotation) is typing.Literal:
        return " or ".join(map(repr, typing.get_args(annotation)))
    return _EXPECTED[annotation]


def _coerce(value: Any, annotation: Any, key: str) -> Any:
    """Convert a YAML/JSON value at ``key`` to the field's annotated type (lists become tuples)."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        return _union(value, typing.get_args(annotation), key)
    if origin is typing.Literal:
        allowed = typing.get_args(annotation)
        if value not in allowed or isinstance(value, bool) != isinstance(allowed[0], bool):
            raise ConfigError(key, f"expected one of {', '.join(map(str, allowed))}, got {value!r}")
        return value
    if origin is tuple:
        (item_type, _ellipsis) = typing.get_args(annotation)
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise ConfigError(key, f"expected a list, got {value!r}")
        return tuple(_coerce(v, item_type, f"{key}[{i}]") for i, v in enumerate(value))
    if origin is dict:
        (key_type, value_type) = typing.get_args(annotation)
        if key_type is not str:
            raise TypeError(f"unsupported config mapping type {annotation!r} for {key}")  # programming error
        if not isinstance(value, Mapping):
            raise ConfigError(key, f"expected a mapping, got {value!r}")
        for k in value:
            if not isinstance(k, str):
                raise ConfigError(key, f"expected text keys, got {k!r}")
        return {k: _coerce(v, value_type, _join(key, k)) for k, v in value.items()}
    if dataclasses.is_dataclass(annotation):
        return _build(annotation, value, key)
    if annotation in _EXPECTED:
        return _plain(value, annotation, key)
    raise TypeError(f"unsupported config field type {annotation!r} for {key}")  # programming error


def _build(cls: type[T], d: Any, path: str, given: Mapping[str, Any] | None = None) -> T:
    """``cls`` from mapping ``d`` at key path ``path`` plus the fields ``given`` by the caller;
    every error is a :class:`ConfigError` whose key is the full path (the class's own checks
    are relative to ``path``)."""
    given = given or {}
    if d is None:
        d = {}
    if not isinstance(d, Mapping):
        raise ConfigError(path, f"expected a mapping, got {type(d).__name__}")
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.init and f.name not in given]
    names = {f.name for f in fields}
    unknown = sorted(set(d) - names, key=str)
    if unknown:
        raise ConfigError(_join(path, str(unknown[0])), f"unknown key; allowed: {sorted(names)}")
    missing = [f.name for f in fields if f.name not in d
               and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if missing:
        raise ConfigError(_join(path, missing[0]), "required key is missing")
    kwargs = {k: _coerce(v, hints[k], _join(path, k)) for k, v in d.items()}
    kwargs.update(given)
    try:
        return cls(**kwargs)
    except ConfigError as err:
        raise ConfigError(_join(path, err.key), err.message) from None
    except ValueError as err:
        raise ConfigError(path, str(err)) from None


def parse_config(cls: type[T], d: Mapping[str, Any] | None, where: str, **given: Any) -> T:
    """Build the frozen config dataclass ``cls`` from mapping ``d`` (``None`` = all defaults).

    Fields passed in ``given`` come from the caller, not the mapping (a name taken
    from the config key): ``d`` may not set them, and they are not coerced.

    Unknown keys, missing required keys, values of the wrong type and values the
    class's checks reject (:func:`check` in ``__post_init__``, at any nesting depth)
    all raise ``ValueError`` of the form ``"{where}.{key path}: ..."``; any other
    ``ValueError`` of a constructor is prefixed with the key path of its mapping.
    """
    try:
        return _build(cls, d, "", given)
    except ConfigError as err:
        raise ValueError(f"{_join(where, err.key)}: {err.message}") from None


def check(condition: bool, key: str, message: str) -> None:
    """Raise :class:`ConfigError` for ``key`` (a field, or a dotted path below one; ``""`` =
    the whole object) unless ``condition`` holds (used by ``__post_init__``)."""
    if not condition:
        raise ConfigError(key, message)
