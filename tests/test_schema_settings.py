"""The schema's settings, stats and report sections cannot drift from the dataclasses that own them.

workflow/schemas/config.schema.yaml restates, for Snakemake's startup validation, the keys,
enums and bounds of medirl.settings (via medirl.variant.CONCEPTS), StatsConfig and
ReportConfig. Each test compares one of those facts, so an edit to one side alone fails here.
"""

from __future__ import annotations

import dataclasses

import jsonschema
import pytest
import yaml

from conftest import REPO
from medirl import settings
from medirl.report.config import ReportConfig
from medirl.study import EXTENDS_KEY, LABEL_KEY, StatsConfig
from medirl.variant import CONCEPTS, resolve_variant

SCHEMA = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
SETTINGS = SCHEMA["$defs"]["settings"]["properties"]

#: Enumerated settings -> the vocabulary of medirl.settings they must equal (order-free).
VOCABULARIES = {"architecture": settings.ARCHITECTURES, "activation": settings.ACTIVATIONS, "loss": settings.LOSSES,
                "timing": settings.TIMINGS, "reduction": settings.REDUCTIONS, "channels": settings.CHANNEL_GROUPS,
                "state_dims": settings.STATE_DIMS}
#: Bounds that depend on another key, which a per-key schema cannot state: each schema
#: description must say so, and the dataclass enforces it (tested below).
CROSS_FIELD = {"oversample": "n_samples"}


def test_settings_keys_are_the_fields_of_the_concept_configs_each_described():
    fields = {f.name for cls in CONCEPTS.values() for f in dataclasses.fields(cls)}
    assert set(SETTINGS) == fields | {LABEL_KEY, EXTENDS_KEY}  # an ablations entry's display name and parent
    assert not [key for key, spec in SETTINGS.items() if not spec.get("description")]


def test_stats_and_report_keys_are_their_config_fields():
    for section, cls in (("stats", StatsConfig), ("report", ReportConfig)):
        assert set(SCHEMA["properties"][section]["properties"]) == {f.name for f in dataclasses.fields(cls)}, section


@pytest.mark.parametrize("key", sorted(VOCABULARIES))
def test_enums_are_the_settings_vocabularies(key):
    spec = SETTINGS[key]
    enum = spec["enum"] if "enum" in spec else spec["items"]["enum"]
    assert sorted(enum) == sorted(VOCABULARIES[key])


def _accepts_schema(key: str, value) -> bool:
    try:
        jsonschema.validate(value, SETTINGS[key])
        return True
    except jsonschema.ValidationError:
        return False


def _accepts_dataclass(key: str, value) -> bool:
    try:
        resolve_variant({key: value}, {}, "probe")
        return True
    except ValueError:
        return False


def _probes(spec: dict) -> list:
    """Values on and beside every numeric bound of a schema entry (of it, of its items or of its ``anyOf`` options)."""
    if "anyOf" in spec:
        return [v for option in spec["anyOf"] for v in _probes(option)]
    target = spec.get("items", spec)
    integer = target.get("type") == "integer"
    step = 1 if integer else 1e-9
    out = []
    for bound in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        if bound in target:
            b = target[bound]
            out += [b - step, b, b + step]
    return [([v] if "items" in spec else v) for v in out]


#: Settings that also take a word beside their numbers -> the word, and a misspelling of it.
WORDS = {"cv_blend": (settings.FIT, "fitt")}


@pytest.mark.parametrize("key", sorted(WORDS))
def test_a_setting_s_word_is_accepted_and_its_misspelling_refused_by_both(key):
    word, typo = WORDS[key]
    assert {word} == {o["const"] for o in SETTINGS[key]["anyOf"] if "const" in o}
    assert _accepts_schema(key, word) and _accepts_dataclass(key, word)
    assert not _accepts_schema(key, typo) and not _accepts_dataclass(key, typo)


BOUNDED = sorted(k for k, spec in SETTINGS.items() if _probes(spec))


@pytest.mark.parametrize("key", BOUNDED)
def test_numeric_bounds_agree_on_and_beside_each_bound(key):
    if key in CROSS_FIELD:
        pytest.skip("cross-field bound: test_cross_field_bounds_are_stated_in_the_schema")
    for value in _probes(SETTINGS[key]):
        assert _accepts_schema(key, value) == _accepts_dataclass(key, value), (key, value)


def test_cross_field_bounds_are_stated_in_the_schema_and_enforced_by_the_dataclass():
    for key, other in CROSS_FIELD.items():
        assert f"at least {other}" in SETTINGS[key]["description"], key
        least = resolve_variant({}, {}, "probe").predict.n_samples
        assert _accepts_dataclass(key, least) and not _accepts_dataclass(key, least - 1)
        assert _accepts_schema(key, least - 1)  # the schema's own bound is looser; the grid refuses it
