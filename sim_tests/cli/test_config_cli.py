"""``reachctl config FILE`` shows the [gripper] beside the joints' servos, checked against the
TOML file itself (read with tomlkit, not with the configuration's reader)."""

from __future__ import annotations

import json

import pytest
import tomlkit

from reachctl.controller.cli.main import main
from sim_tests.conftest import CONFIGS, shared_scene


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    return code, capsys.readouterr().out


def test_the_gripper_is_shown_in_text_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    shared_scene("wx250s")
    path = CONFIGS / "wx250s.toml"
    table = tomlkit.parse(path.read_text())["gripper"].unwrap()
    code, out = run(capsys, "config", str(path), "--json")
    assert code == 0
    shown = json.loads(out)["gripper"]
    assert {k: shown[k] for k in table} == table
    assert shown["zero"] == 2048 and shown["direction"] == 1 and shown["max_velocity"] > 0
    code, out = run(capsys, "config", str(path))
    lines = out.splitlines()
    assert code == 0
    k = next(i for i, line in enumerate(lines) if line.startswith("gripper: "))
    assert lines[k].startswith(
        f"gripper: id {table['id']} {table['servo']}, open {table['open']:+.4f} rad,"
        f" closed {table['closed']:+.4f} rad, grip current {table['current']:.3f} A, vmax "
    )
    assert lines[k + 1] == (
        f"  finger joint {table['joint']!r}: jaws {table['open_width']:.4f} m open,"
        f" {table['closed_width']:.4f} m closed"
    )


def test_a_config_without_a_gripper_says_none(capsys: pytest.CaptureFixture[str]) -> None:
    path = CONFIGS / "arm6.toml"
    code, out = run(capsys, "config", str(path), "--json")
    assert code == 0 and json.loads(out)["gripper"] is None
    code, out = run(capsys, "config", str(path))
    assert code == 0 and "gripper" not in out
