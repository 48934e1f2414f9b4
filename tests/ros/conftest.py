"""Fixtures of the node's integration tests (helpers in ``_rosnode.py``)."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

from _rosnode import FAST, RunningNode, close_node, domain_range, start_node


def pytest_configure(config: pytest.Config) -> None:
    """Refuse a UAV_TEST_DOMAINS that names ids ROS 2 cannot use, before any test runs."""
    domain_range()


@pytest.fixture(scope="module")
def planner(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningNode]:
    """One planner node on the default instance, shared by a module's tests."""
    node = start_node(tmp_path_factory.mktemp("node"), *FAST)
    yield node
    close_node(node)
