"""config/README.md is the generated reference of every config key (medirl.config_reference)."""

from __future__ import annotations

import dataclasses

import yaml

from conftest import REPO
from medirl.baselines import BaselineSpec
from medirl.config_reference import field_docs, reference_markdown
from medirl.report.config import ReportConfig
from medirl.study import StatsConfig
from medirl.variant import CONCEPTS


def test_the_shipped_reference_page_is_what_the_code_generates():
    assert (REPO / "config" / "README.md").read_text(encoding="utf-8") == reference_markdown(), (
        "config/README.md is stale: python -m medirl.config_reference > config/README.md")


def test_every_key_a_config_can_give_is_on_the_page_with_what_it_does():
    page = reference_markdown()
    for cls in (*CONCEPTS.values(), BaselineSpec, StatsConfig, ReportConfig):
        docs = field_docs(cls)
        for field in dataclasses.fields(cls):
            assert docs.get(field.name), f"{cls.__name__}.{field.name} has no docstring"
            assert f"| `{field.name}` |" in page, field.name
    for schema in ("config.schema.yaml", "dataset.schema.yaml"):
        for key in yaml.safe_load((REPO / "workflow/schemas" / schema).read_text())["properties"]:
            assert f"| `{key}` |" in page, key
