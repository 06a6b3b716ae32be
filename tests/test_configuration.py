"""medirl.configuration.parse_config: plain fields, nested dataclasses, lists, mappings,
kind-tagged unions, and errors that name the full key path."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import pytest

from medirl.configuration import check, parse_config


@dataclass(frozen=True)
class Leaf:
    """A nested config with its own check."""

    size: int
    colour: Literal["red", "blue"] = "red"
    label: str | int | None = None

    def __post_init__(self) -> None:
        check(self.size >= 1, "size", f"must be >= 1, got {self.size}")
        if self.label == "boom":
            raise ValueError("label boom is not allowed")  # a plain ValueError, not via check


@dataclass(frozen=True)
class Circle:
    kind: Literal["circle"]
    radius: float


@dataclass(frozen=True)
class Box:
    kind: Literal["box", "square"]
    width: float = 1.0


@dataclass(frozen=True)
class Root:
    name: str
    leaf: Leaf
    leaves: tuple[Leaf, ...] = ()
    named: dict[str, Leaf] | None = None
    shapes: dict[str, Circle | Box] | None = None
    ratio: float = 0.5
    on: bool = False

    def __post_init__(self) -> None:
        check(self.named is None or "bad" not in self.named, "named.bad", "reserved name")


def parse(d: dict, **given) -> Root:
    return parse_config(Root, d, "top", **given)


def test_nested_lists_mappings_and_tagged_unions_are_built():
    root = parse({"name": "n", "leaf": {"size": 2, "label": 7}, "leaves": [{"size": 1, "colour": "blue"}],
                  "named": {"a": {"size": 3, "label": "x"}},
                  "shapes": {"c": {"kind": "circle", "radius": 2}, "s": {"kind": "square"}}, "ratio": 1})
    assert root.leaf == Leaf(size=2, label=7)
    assert root.leaves == (Leaf(size=1, colour="blue"),)
    assert root.named == {"a": Leaf(size=3, label="x")}
    assert root.shapes == {"c": Circle(kind="circle", radius=2.0), "s": Box(kind="square")}
    assert isinstance(root.ratio, float) and root.ratio == 1.0
    assert parse({"name": "n", "leaf": {"size": 1}}).leaves == ()


def test_given_fields_come_from_the_caller_not_the_mapping():
    assert parse({"leaf": {"size": 1}}, name="from_key").name == "from_key"
    with pytest.raises(ValueError, match=r"^top\.name: unknown key; allowed: \['leaf', 'leaves', 'named', "):
        parse({"name": "n", "leaf": {"size": 1}}, name="from_key")


OK = {"name": "n", "leaf": {"size": 1}}


@pytest.mark.parametrize("over, message", [
    ({"leaf": {"size": 0}}, r"top\.leaf\.size: must be >= 1, got 0"),                       # nested check
    ({"leaf": {"size": 1, "sise": 2}}, r"top\.leaf\.sise: unknown key; allowed: \['colour', 'label', 'size'\]"),
    ({"leaf": {}}, r"top\.leaf\.size: required key is missing"),
    ({"leaf": [1]}, r"top\.leaf: expected a mapping, got list"),
    ({"leaf": {"size": 1, "colour": "green"}}, r"top\.leaf\.colour: expected one of red, blue, got 'green'"),
    ({"leaf": {"size": 1, "label": 1.5}}, r"top\.leaf\.label: expected a string or an integer, got 1\.5"),
    ({"leaf": {"size": 1, "label": "boom"}}, r"top\.leaf: label boom is not allowed"),  # plain ValueError
    ({"leaf": {"size": True}}, r"top\.leaf\.size: expected an integer, got True"),
    ({"leaves": [{"size": 1}, {"size": -1}]}, r"top\.leaves\[1\]\.size: must be >= 1"),
    ({"leaves": {"size": 1}}, r"top\.leaves: expected a list"),
    ({"named": {"a": {"size": "big"}}}, r"top\.named\.a\.size: expected an integer, got 'big'"),
    ({"named": [1, 2]}, r"top\.named: expected a mapping, got \[1, 2\]"),
    ({"named": {"bad": {"size": 1}}}, r"top\.named\.bad: reserved name"),                  # check on a path
    ({"shapes": {"c": {"radius": 1}}}, r"top\.shapes\.c\.kind: required key is missing; one of circle, box, square"),
    ({"shapes": {"c": {"kind": "star"}}}, r"top\.shapes\.c\.kind: expected one of circle, box, square, got 'star'"),
    ({"shapes": {"c": {"kind": "circle", "width": 1}}}, r"top\.shapes\.c\.width: unknown key; allowed: \['kind', 'radius'\]"),
    ({"shapes": {"c": "circle"}}, r"top\.shapes\.c: expected a mapping with kind"),
    ({"ratio": float("nan")}, r"top\.ratio: expected a finite number"),
    ({"on": "yes"}, r"top\.on: expected true/false, got 'yes'"),
])
def test_errors_name_the_full_key_path(over, message):
    with pytest.raises(ValueError, match="^" + message):
        parse({**OK, **over})


def test_top_level_must_be_a_mapping_and_none_means_defaults():
    with pytest.raises(ValueError, match=r"^top: expected a mapping, got list"):
        parse_config(Root, [], "top")
    assert parse_config(Leaf, {"size": 4}, "x") == Leaf(size=4)
    with pytest.raises(ValueError, match=r"^x\.size: required key is missing"):
        parse_config(Leaf, None, "x")
