"""Changing a configuration's joint keys in place (controller.config.edit): only the values
given change, comments and layout stay, and a change that does not load is not written."""

from __future__ import annotations

import difflib
import re
from pathlib import Path

import pytest

from reachctl.controller.config.edit import write_joint_keys
from reachctl.controller.config.load import load_config
from reachctl.controller.errors import ConfigError
from sim_tests.conftest import CONFIGS


def _copy(tmp_path: Path) -> Path:
    """config/desk4.toml with a comment after joint3's direction."""
    path = tmp_path / "desk4.toml"
    text = (CONFIGS / "desk4.toml").read_text()
    marker = 'name = "joint3"\nid = 13\nservo = "xm430_w350"\nzero = 2048\ndirection = 1\n'
    assert marker in text
    path.write_text(text.replace(marker, marker[:-1] + "   # as mounted\n# the elbow\n"))
    return path


def test_only_the_given_values_change(tmp_path: Path) -> None:
    path = _copy(tmp_path)
    before = path.read_text().splitlines()
    write_joint_keys(path, {"joint3": {"zero": 1234, "direction": -1, "max": 1.25}})
    after = path.read_text().splitlines()
    diff = [d for d in difflib.ndiff(before, after) if d[:1] in "+-"]
    assert sorted(d for d in diff if d[0] == "-") == [
        "- direction = 1   # as mounted",
        "- zero = 2048",
    ]
    assert sorted(d for d in diff if d[0] == "+") == [
        "+ direction = -1   # as mounted",
        "+ max = 1.25",
        "+ zero = 1234",
    ]
    elbow = load_config(path).joints[2]
    assert (elbow.zero, elbow.direction, elbow.max) == (1234, -1, 1.25)
    assert "# the elbow" in after


@pytest.mark.parametrize(
    ("changes", "problem"),
    [
        ({"joint3": {"max": 9.0}}, "joints[2].max: 9.0 is out of range"),
        ({"no_such_joint": {"zero": 1}}, "no [[joints]] entry named 'no_such_joint'"),
    ],
)
def test_a_change_that_does_not_load_is_not_written(
    tmp_path: Path, changes: dict[str, dict[str, object]], problem: str
) -> None:
    path = _copy(tmp_path)
    before = path.read_bytes()
    with pytest.raises(ConfigError, match=re.escape(problem)) as caught:
        write_joint_keys(path, changes)
    assert str(caught.value).startswith(str(path))
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["desk4.toml"]
