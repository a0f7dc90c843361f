"""``reachctl grip`` on the shipped WidowX configuration against ``reachctl sim-servo`` with an
object between the jaws (its own process, a real pty, the real SDK): widths in metres, and the
grasp's validation in the shared scene (skipped where the scene is absent)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from reachctl.controller.cli.main import main
from reachctl.controller.config.load import load_config
from sim_tests.conftest import CONFIGS, shared_scene
from sim_tests.hw.bus_helpers import sim_servo

WX250S = CONFIGS / "wx250s.toml"
RAD_PER_TICK = 2 * math.pi / 4096


@pytest.fixture
def wx250s() -> Path:
    shared_scene("wx250s")
    return WX250S


def grip_json(capsys, *args: str) -> tuple[int, dict]:
    code = main(["grip", *args, "--json"])
    out, err = capsys.readouterr()
    assert out, err
    return code, json.loads(out)


def test_grip_closes_on_the_emulated_object_at_its_width(wx250s: Path, capsys) -> None:
    config = load_config(wx250s).gripper
    assert config is not None and config.open_width and config.closed_width
    # one tick of the servo is this much width: the tolerance of a stop at the object
    per_tick = (
        RAD_PER_TICK * (config.open_width - config.closed_width) / (config.open - config.closed)
    )
    with sim_servo(wx250s, "--object-width", "0.03") as port:
        code, closed = grip_json(capsys, "close", "--config", str(wx250s), "--port", port)
        code_open, opened = grip_json(capsys, "open", "--config", str(wx250s), "--port", port)
        code_w, half = grip_json(capsys, "--width", "0.04", "--config", str(wx250s), "--port", port)
    assert (code, code_open, code_w) == (0, 0, 0)
    assert closed["holding"] and closed["mode"] == "position" and not closed["sensed"]
    assert abs(closed["width"] - 0.03) <= per_tick
    assert closed["current"] == pytest.approx(closed["limit"], abs=1.3e-3)  # 0.1 % load steps
    assert closed["limit"] == pytest.approx(0.5, abs=1.3 / 885)  # Goal PWM steps
    assert not opened["holding"] and abs(opened["width"] - 0.052) <= per_tick
    assert not half["holding"] and abs(half["width"] - 0.04) <= per_tick


def test_grip_text_names_what_happened(wx250s: Path, capsys) -> None:
    with sim_servo(wx250s) as port:
        code = main(["grip", "close", "--config", str(wx250s), "--port", port])
    out, _ = capsys.readouterr()
    assert code == 0
    assert "servo 9 (xl430_w250, position mode): reached the goal: nothing in the jaws" in out
    assert "estimated from Present Load" in out


def test_an_object_wider_than_the_jaws_is_bad_input_for_sim_servo(wx250s: Path, capsys) -> None:
    code = main(["sim-servo", "--config", str(wx250s), "--object-width", "0.2"])
    _, err = capsys.readouterr()
    assert code == 2
    assert "width 0.2 m is outside the gripper's 0.008 to 0.052 m" in err
    assert err.count("\n") == 1


def test_grip_validate_passes_a_grasp_and_fails_an_overload(wx250s: Path, capsys) -> None:
    args = ["grip", "close", "--validate", "--object-width", "0.03", "--config", str(wx250s)]
    code, report = grip_json(capsys, *args[1:])
    assert code == 0 and report["ok"], report
    assert sorted(report["touching"]) == ["wx250s/left_finger_link", "wx250s/right_finger_link"]
    code = main([*args, "--current", "2.0"])
    out, _ = capsys.readouterr()
    assert code == 1
    assert "effort: the gripper holds with" in out and "beyond xl430_w250's limit 1.300 A" in out
