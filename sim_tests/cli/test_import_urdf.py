"""A URDF arm end to end: ``reachctl import`` writes the MJCF reachctl validates with, IK,
``reach`` and ``check`` run on the shared SO-ARM101's URDF, and bad input (a broken URDF, a
missing mesh, files in the way) is one line, exit 2, nothing written."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from reachctl.controller.cli.main import main
from reachctl.controller.config.load import load_config
from reachctl.controller.ik.solve import solve
from reachctl.controller.ik.target import Target
from sim_tests.conftest import So101
from sim_tests.hw.bus_helpers import config_file

TASKS = """[suite]
name = "so101-urdf"
config = "so101_urdf.toml"

[[tasks]]
name = "front"
target = [0.374, -0.068, 0.105]
duration = 1.5
expect = "pass"

[[tasks]]
name = "far"
target = [0.8, 0.0, 0.3]
expect = "unreachable"
"""


def run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    status = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture
def urdf_config(tmp_path: Path, so101: So101) -> Path:
    """config/so101_urdf.toml with the URDF where the shared scenes are."""
    return config_file(tmp_path, "so101_urdf", model=str(so101.urdf))


def broken_mesh_urdf(tmp_path: Path, so101: So101) -> Path:
    """The URDF with absolute mesh paths, one collision mesh missing."""
    tree = ET.parse(so101.urdf)
    for i, mesh in enumerate(tree.getroot().iter("mesh")):
        name = "gone.stl" if i == 1 else mesh.get("filename")
        mesh.set("filename", f"{so101.urdf.parent}/{name}")
    path = tmp_path / "robot.urdf"
    tree.write(path)
    return path


class TestImport:
    def test_it_writes_the_mjcf_that_validates_the_arm(
        self, capsys: pytest.CaptureFixture[str], tmp_path: Path, so101: So101, urdf_config: Path
    ) -> None:
        out = tmp_path / "so101"
        status, text, err = run(capsys, "import", so101.urdf, "--config", urdf_config, "-o", out)
        assert status == 0, err
        xml = out / "so101_new_calib.xml"
        lines = text.splitlines()
        assert lines[0] == (f"{so101.urdf} -> {xml}: 8 bodies, 6 joints, 5 actuators, 18 geoms")
        assert "added on shoulder_pan, shoulder_lift" in lines[1]
        assert lines[2] == "scene: floor and light added"
        assert lines[3] == f"meshes: 13 copied to {out / 'meshes'}"
        assert lines[4] == (
            f'use it: model = "so101/so101_new_calib.xml" in [arm] of {urdf_config},'
            f" or --model {xml}"
        )
        status, text, err = run(
            capsys, "reach", "--config", urdf_config, "--model", xml,
            "--target", 0.374, -0.068, 0.105, "--json",
        )  # fmt: skip
        assert status == 0, err
        assert json.loads(text)["ok"] is True

    def test_json(
        self, capsys: pytest.CaptureFixture[str], tmp_path: Path, so101: So101, urdf_config: Path
    ) -> None:
        out = tmp_path / "arm"
        args = ("import", so101.urdf, "--config", urdf_config, "-o", out, "--json")
        status, text, _ = run(capsys, *args)
        result = json.loads(text)
        assert status == 0 and result["ee"] == "gripper_frame_link"
        assert result["scene_added"] is True and len(result["meshes"]) == 13
        assert result["added"] == result["joints"]
        assert run(capsys, *args)[0] == 2
        assert run(capsys, *args, "--force")[0] == 0

    @pytest.mark.parametrize(
        ("case", "message"),
        [
            ("broken", r"robot.urdf: not a URDF MuJoCo can read: XML parse error"),
            ("mesh", r"robot.urdf: mesh file '.*/gone.stl' not found \(looked in"),
            ("not-urdf", r"robot.xml: import takes a URDF file"),
            ("in-the-way", r"/arm: exists and is not a folder"),
        ],
    )
    def test_bad_input_is_one_line_and_writes_nothing(
        self,
        capsys: pytest.CaptureFixture[str],
        tmp_path: Path,
        so101: So101,
        urdf_config: Path,
        case: str,
        message: str,
    ) -> None:
        urdf = tmp_path / "robot.urdf"
        out = tmp_path / "out" / "arm"
        if case == "broken":
            urdf.write_text('<robot name="r"><link name="base_link"></robot>')
        elif case == "mesh":
            urdf = broken_mesh_urdf(tmp_path, so101)
        elif case == "not-urdf":
            urdf = tmp_path / "robot.xml"
            urdf.write_text("<mujoco/>")
        else:
            urdf = so101.urdf
            out.parent.mkdir()
            out.write_text("")
        before = sorted(tmp_path.rglob("*"))
        status, text, err = run(capsys, "import", urdf, "--config", urdf_config, "-o", out)
        assert status == 2 and text == ""
        assert err.count("\n") == 1 and err.startswith("reachctl import: error: ")
        assert re.search(message, err), err
        assert sorted(tmp_path.rglob("*")) == before


class TestOnTheUrdf:
    def test_ik_reaches_poses_of_the_arm(self, urdf_config: Path) -> None:
        arm = load_config(urdf_config).arm
        data = mujoco.MjData(arm.model)
        rng = np.random.default_rng(4)
        for q in rng.uniform(arm.lower, arm.upper, (20, arm.dof)):
            data.qpos[:] = arm.qpos(q)
            mujoco.mj_kinematics(arm.model, data)
            quat = np.empty(4)
            mujoco.mju_mat2Quat(quat, data.xmat[arm.ee_id])
            target = Target.make(data.xpos[arm.ee_id].copy(), quat)
            result = solve(arm, target, time_limit=None, pos_tol=1e-6, rot_tol=1e-5)
            assert result.converged, result
            data.qpos[:] = arm.qpos(result.q)
            mujoco.mj_kinematics(arm.model, data)
            assert np.linalg.norm(data.xpos[arm.ee_id] - target.pos) < 1e-6

    def test_reach_on_the_urdf_config(
        self, capsys: pytest.CaptureFixture[str], urdf_config: Path
    ) -> None:
        args = ("reach", "--config", urdf_config, "--target", 0.374, -0.068, 0.105)
        status, text, err = run(capsys, *args)
        assert status == 0, text + err
        assert "added on shoulder_pan" in text and text.rstrip().endswith("PASS")

    def test_reach_on_the_bare_urdf(self, capsys: pytest.CaptureFixture[str], so101: So101) -> None:
        status, text, err = run(
            capsys, "reach", so101.urdf, "--ee", "gripper_frame_link", "--servo", "xm430_w210",
            "--target", 0.373, 0.014, 0.262, "--json",
        )  # fmt: skip
        assert status == 0, err
        assert json.loads(text)["ok"] is True

    def test_check_a_suite_on_the_urdf(
        self, capsys: pytest.CaptureFixture[str], tmp_path: Path, urdf_config: Path
    ) -> None:
        suite = tmp_path / "tasks.toml"
        suite.write_text(TASKS)
        status, text, err = run(capsys, "check", suite, "--jobs", 1)
        assert status == 0, text + err
        assert "so101-urdf: 2 tasks, 2 as expected, 0 unexpected" in text
