"""Reading BVH: the shared clip's structure, the channel conventions, and every problem a file
can have named with its line number (and, through the CLI, one line and exit status 2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from reachctl.controller.cli.main import main
from reachctl.controller.errors import BvhError
from reachctl.controller.mocap.bvh import parse_bvh, read_bvh
from reachctl.controller.mocap.clip import Clip
from sim_tests.mocap.conftest import chain_bvh, write

GOOD = chain_bvh("3 Zrotation Xrotation Yrotation", ["10 20 30", "0 0 0"])


def test_the_shared_clip_is_read_as_its_readme_says(cmu: Clip) -> None:
    skeleton = cmu.skeleton
    assert len(skeleton.joints) == 31 and len(skeleton.end_sites) == 7
    assert cmu.frames == 75 and cmu.frame_time == 0.0083333  # the literal value, not 1/120
    assert skeleton.channel_count == 6 + 30 * 3 == cmu.motion.shape[1]
    root = skeleton.nodes[0]
    assert root.channels == (
        "Xposition",
        "Yposition",
        "Zposition",
        "Zrotation",
        "Yrotation",
        "Xrotation",
    )
    assert {j.order for j in skeleton.joints[1:]} == {"ZYX"}
    assert "RightHandIndex1_End" in skeleton.names
    assert skeleton.nodes[skeleton.index("RightHandIndex1_End")].end_site
    assert not cmu.motion.flags.writeable


def test_names_order_and_columns_of_a_small_clip() -> None:
    clip = parse_bvh(GOOD)
    assert clip.skeleton.names == ("Root", "Child", "Child_End")
    assert [n.parent for n in clip.skeleton.nodes] == [-1, 0, 1]
    root = clip.skeleton.nodes[0]
    assert root.rotations == ((0, 2), (1, 0), (2, 1))  # Z, X, Y in the order written
    assert clip.motion.tolist() == [[10, 20, 30], [0, 0, 0]]


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        (GOOD.replace("JOINT Child", "JOINTT Child"), 6, "unknown token 'JOINTT'"),
        (
            GOOD.replace("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"),
            5,
            "unknown channel 'Wrotation'",
        ),
        (
            GOOD.replace("OFFSET 1 0 0", "OFFSET 1 0"),
            9,
            "OFFSET Z must be a number, got 'CHANNELS'",
        ),
        (GOOD.replace("10 20 30", "10 20"), 19, "frame 0 has 2 values, the channels need 3"),
        (GOOD.replace("30\n0 0 0\n", "30\n0 0 0 0\n"), 20, "frame 1 has 4 values"),
        (GOOD.replace("10 20 30", "10 nan 30"), 19, "value 2 is 'nan', not finite"),
        (GOOD.replace("10 20 30", "10 abc 30"), 19, "'abc' is not a number"),
        (
            GOOD.replace("    }\n  }\n}", "    }\n  }"),
            15,
            "missing '}' closing 'Root' (opened on line 2)",
        ),
        (GOOD.replace("Frames: 2", "Frames: 3"), 20, "Frames: says 3, the file has 2"),
        (GOOD.replace("Frame Time: 0.01", "Frame Time: -1"), 18, "Frame Time: must be positive"),
        (GOOD.replace("MOTION\n", ""), 16, "unknown token 'Frames:'"),
        (GOOD.replace("OFFSET 0 1 0", "OFFSET 0 inf 0"), 12, "OFFSET Y must be finite"),
        (GOOD.replace("JOINT Child", "JOINT Root"), 6, "a second node named 'Root'"),
    ],
    ids=[
        "unknown-token",
        "unknown-channel",
        "short-offset",
        "few-values",
        "many-values",
        "nan",
        "not-a-number",
        "missing-brace",
        "frame-count",
        "frame-time",
        "no-motion",
        "inf-offset",
        "duplicate-name",
    ],
)
def test_a_bad_file_names_the_line_and_the_problem(text: str, line: int, words: str) -> None:
    with pytest.raises(BvhError) as caught:
        parse_bvh(text, "bad.bvh")
    assert caught.value.line == line, str(caught.value)
    assert words in str(caught.value)
    assert str(caught.value).startswith(f"bad.bvh: line {line}: ")
    assert "\n" not in str(caught.value)


def test_the_cli_says_one_line_and_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, GOOD.replace("10 20 30", "10 NaN 30"))
    for argv in (["mocap", "info", str(path)], ["mocap", "fk", str(path), "--frame", "0"]):
        assert main(argv) == 2
        captured = capsys.readouterr()
        assert captured.out == ""
        assert captured.err.strip().count("\n") == 0
        assert f"{path}: line 19: frame 0: value 2 is 'NaN', not finite" in captured.err


def test_a_missing_file_is_one_line_too(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["mocap", "info", str(tmp_path / "none.bvh")]) == 2
    assert "none.bvh: cannot be read" in capsys.readouterr().err


def test_position_channels_are_read_on_any_joint_in_any_order() -> None:
    clip = parse_bvh(
        chain_bvh(
            "6 Zrotation Xposition Yrotation Yposition Zposition Xrotation",
            ["1 2 3 4 5 6"],
            child_channels="2 Zposition Xrotation",
        ).replace("5 6\n", "5 6 7 8\n")
    )
    root, child = clip.skeleton.nodes[:2]
    assert root.positions == ((1, 0), (3, 1), (4, 2))
    assert root.rotations == ((0, 2), (2, 1), (5, 0))
    assert root.order == "XYZ/ZYX"
    assert child.positions == ((6, 2),) and child.rotations == ((7, 0),)
    assert np.array_equal(clip.motion[0], np.arange(1, 9))


def test_read_bvh_keeps_the_source(tmp_path: Path) -> None:
    clip = read_bvh(write(tmp_path, GOOD))
    assert clip.source == tmp_path / "clip.bvh"
    assert clip.rate == pytest.approx(100.0) and clip.duration == pytest.approx(0.01)
