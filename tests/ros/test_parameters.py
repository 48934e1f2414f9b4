"""One parameter table: what a node declares, the dataclass defaults, the shipped params file
and the table in docs/node.md all agree (name, default, type, range, read-only)."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import rclpy
import yaml
from _rosnode import next_domain_id
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.node import Node

from uav_planner.ros.parameters import SPECS, PlannerParams, declare_parameters

REPO = Path(__file__).resolve().parents[2]
_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


@pytest.fixture(scope="module")
def declared() -> Iterator[Node]:
    """A node (no executor, no spinning) with the planner's parameters declared on it."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=next_domain_id())
    node = Node("param_table_probe", context=ctx, start_parameter_services=False)
    try:
        params, problems = declare_parameters(node)
        assert problems == [] and params == PlannerParams()
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def _doc_value(text: str) -> Any:
    """A default as docs/node.md writes it: `DE`, 10, 4 000 000, 0.0, false."""
    t = text.strip().strip("`").replace(" ", "").replace("\u2009", "")
    if t in ("true", "false"):
        return t == "true"
    for conv in (int, float):
        try:
            return conv(t)
        except ValueError:
            pass
    return t


def _doc_table() -> dict[str, tuple[Any, str]]:
    """``name -> (default, range column)`` from the parameter table of docs/node.md."""
    text = (REPO / "docs" / "node.md").read_text()
    section = text[text.index("## Parameters"):text.index("\n## ", text.index("## Parameters") + 5)]
    rows: dict[str, tuple[Any, str]] = {}
    for line in section.splitlines():
        m = re.match(r"^\| `([a-z_]+)` \|([^|]*)\|([^|]*)\|", line)
        if m:
            assert m.group(1) not in rows, f"docs/node.md lists {m.group(1)} twice"
            rows[m.group(1)] = (_doc_value(m.group(2)), m.group(3).strip())
    return rows


def test_declared_defaults_types_and_ranges_match_the_table(declared: Node) -> None:
    fields = {f.name: f for f in dataclasses.fields(PlannerParams)}
    assert [s.name for s in SPECS] == list(fields)
    for spec in SPECS:
        value = declared.get_parameter(spec.name).value
        assert value == spec.default == fields[spec.name].default, spec.name
        assert type(value) is type(spec.default), spec.name
        d = declared.describe_parameter(spec.name)
        assert d.type == _TYPES[type(spec.default)], spec.name
        assert d.read_only == spec.read_only and d.description == spec.description, spec.name
        rng = list(d.integer_range) + list(d.floating_point_range)
        if spec.lo is None:
            assert rng == [], spec.name
        else:
            assert (rng[0].from_value, rng[0].to_value) == (spec.lo, spec.hi), spec.name


def test_params_file_lists_every_parameter_with_its_default() -> None:
    data = yaml.safe_load((REPO / "uav_planner" / "config" / "params.yaml").read_text())
    values = data["/**"]["ros__parameters"]
    assert list(values) == [s.name for s in SPECS]
    for spec in SPECS:
        v = values[spec.name]
        assert spec.check(v) is None, spec.name
        assert v == spec.default and type(v) is type(spec.default), spec.name


def test_docs_table_lists_every_parameter_with_its_default() -> None:
    rows = _doc_table()
    assert list(rows) == [s.name for s in SPECS]
    for spec in SPECS:
        default, rng = rows[spec.name]
        if isinstance(spec.default, float):
            assert isinstance(default, (int, float)) and math.isclose(default, spec.default), spec.name
        else:
            assert default == spec.default and type(default) is type(spec.default), spec.name
        assert ("read-only" in rng) == spec.read_only, spec.name
