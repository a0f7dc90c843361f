"""A configuration naming a URDF: ``arm.mesh_path`` (folders relative to the file) finds the
meshes of a URDF kept away from them; mistakes name the file and key."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from reachctl.controller.config.load import load_config
from reachctl.controller.errors import ConfigError
from sim_tests.conftest import CONFIGS, So101


def urdf_config(tmp_path: Path, so101: So101, mesh_path: str | None) -> Path:
    """config/so101_urdf.toml as tmp/cfg/arm.toml, its model a copy of the URDF in tmp/urdf
    (away from its meshes), with ``mesh_path`` in [arm] where given."""
    (tmp_path / "urdf").mkdir()
    (tmp_path / "cfg").mkdir()
    shutil.copyfile(so101.urdf, tmp_path / "urdf" / "robot.urdf")
    text = (CONFIGS / "so101_urdf.toml").read_text()
    model = 'model = "../urdf/robot.urdf"' + (
        "" if mesh_path is None else f"\nmesh_path = {mesh_path}"
    )
    text = text.replace('model = "../../shared/scenes/so101/so101_new_calib.urdf"', model)
    path = tmp_path / "cfg" / "arm.toml"
    path.write_text(text)
    return path


def test_mesh_path_is_relative_to_the_config(tmp_path: Path, so101: So101) -> None:
    folder = os.path.relpath(so101.urdf.parent, tmp_path / "cfg")
    config = load_config(urdf_config(tmp_path, so101, f'["{folder}"]'))
    assert config.arm.ee == "gripper_frame_link" and config.arm.dof == 5
    assert config.arm.mesh_path == (tmp_path / "cfg" / folder,)


def test_one_folder_may_be_a_string(tmp_path: Path, so101: So101) -> None:
    config = load_config(urdf_config(tmp_path, so101, f'"{so101.urdf.parent}"'))
    assert config.arm.mesh_path == (so101.urdf.parent,)


@pytest.mark.parametrize(
    ("mesh_path", "message"),
    [
        (None, r"arm: .*robot.urdf: mesh file 'assets/base_motor_holder_so101_v1.stl' not found"),
        ('"nowhere"', r"arm.mesh_path: .*cfg/nowhere: no such folder"),
        ("3", r"arm.mesh_path: "),
        ("[1, 2]", r"arm.mesh_path: \[1, 2\] must be a folder or a list of folders"),
    ],
)
def test_mistakes_name_the_file_and_key(
    tmp_path: Path, so101: So101, mesh_path: str | None, message: str
) -> None:
    path = urdf_config(tmp_path, so101, mesh_path)
    with pytest.raises(ConfigError, match=message) as err:
        load_config(path)
    assert str(err.value).startswith(f"{path}: ") and "\n" not in str(err.value)
