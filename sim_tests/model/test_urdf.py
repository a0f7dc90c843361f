"""URDF arms through MuJoCo's own importer: the shared SO-ARM101's URDF against its MJCF (both
made from one CAD model), the end-effector frame on a fixed joint, mesh paths, bad files.

Poses are compared by MuJoCo's mj_kinematics on each compiled model; the fixed joint's origin
is read from the URDF's XML by the test itself."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from reachctl.controller.errors import ModelError
from reachctl.controller.model.arm import Arm, load_arm
from reachctl.controller.model.kinematics import forward_batch
from reachctl.controller.model.urdf import compile_urdf, find_mesh, urdf_spec
from sim_tests.conftest import So101

EE_URDF, EE_MJCF = "gripper_frame_link", "gripperframe"
RANDOM_POSES = 300
QUARTER_Y = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
"""A quarter turn about y (-π/2): the MJCF site's axes in the URDF link's frame."""


def rotation_angle(rot: np.ndarray) -> float:
    """The angle (rad) of a rotation matrix, through MuJoCo's quaternion."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).reshape(-1))
    return 2 * math.atan2(float(np.linalg.norm(quat[1:])), abs(float(quat[0])))


def mujoco_poses(arm: Arm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N, 3), rotations (N, 3, 3)) of the arm's end-effector site or body at
    each row of ``q`` (N, dof), by mj_kinematics of its model (found by name)."""
    model = arm.model
    data = mujoco.MjData(model)
    site = arm.ee_kind == "site"
    obj = mujoco.mjtObj.mjOBJ_SITE if site else mujoco.mjtObj.mjOBJ_BODY
    idx = mujoco.mj_name2id(model, obj, arm.ee)
    assert idx >= 0, arm.ee
    pos, rot = np.empty((len(q), 3)), np.empty((len(q), 3, 3))
    for i, row in enumerate(q):
        data.qpos[:] = arm.qpos(row)
        mujoco.mj_kinematics(model, data)
        xpos, xmat = (data.site_xpos, data.site_xmat) if site else (data.xpos, data.xmat)
        pos[i], rot[i] = xpos[idx], xmat[idx].reshape(3, 3)
    return pos, rot


class TestSo101UrdfAgainstMjcf:
    def test_the_end_effectors_agree_over_random_configurations(self, so101: So101) -> None:
        urdf = load_arm(so101.urdf, ee=EE_URDF)
        mjcf = load_arm(so101.scene, ee=EE_MJCF)
        assert urdf.joint_names == mjcf.joint_names
        np.testing.assert_allclose(urdf.lower, mjcf.lower, atol=1e-5)
        np.testing.assert_allclose(urdf.upper, mjcf.upper, atol=1e-5)
        q = np.random.default_rng(12).uniform(mjcf.lower, mjcf.upper, (RANDOM_POSES, mjcf.dof))
        pos_u, rot_u = mujoco_poses(urdf, q)
        pos_m, rot_m = mujoco_poses(mjcf, q)
        assert np.linalg.norm(pos_u - pos_m, axis=1).max() < 1e-5
        # R_mjcf = R_urdf · QUARTER_Y at every pose: the angle of QUARTER_Y^T R_urdf^T R_mjcf
        off = np.einsum("ji,nkj,nkl->nil", QUARTER_Y, rot_u, rot_m)
        assert max(rotation_angle(r) for r in off) < 2e-5

    def test_reachctl_fk_of_the_urdf_is_mujocos(self, so101: So101) -> None:
        arm = load_arm(so101.urdf, ee=EE_URDF)
        q = np.random.default_rng(3).uniform(arm.lower, arm.upper, (50, arm.dof))
        pose = forward_batch(arm, q)
        pos, rot = mujoco_poses(arm, q)
        np.testing.assert_allclose(pose.pos, pos, atol=1e-12)
        np.testing.assert_allclose(pose.rot, rot, atol=1e-12)


class TestFixedJointFrame:
    def test_mujocos_default_import_fuses_it_away(self, so101: So101) -> None:
        fused = mujoco.MjModel.from_xml_path(str(so101.urdf))
        assert mujoco.mj_name2id(fused, mujoco.mjtObj.mjOBJ_BODY, EE_URDF) < 0

    def test_it_is_kept_at_the_fixed_joints_origin(self, so101: So101) -> None:
        joints = ET.parse(so101.urdf).getroot().iter("joint")
        joint = next(j for j in joints if j.find(f"child[@link='{EE_URDF}']") is not None)
        assert joint.get("type") == "fixed"
        origin = joint.find("origin")
        assert origin is not None
        xyz = np.array(origin.get("xyz", "0 0 0").split(), dtype=float)
        rpy = np.array(origin.get("rpy", "0 0 0").split(), dtype=float)
        expected_quat = np.empty(4)
        mujoco.mju_euler2Quat(expected_quat, rpy, "XYZ")  # URDF: roll, pitch, yaw about fixed axes
        model = compile_urdf(so101.urdf)
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, EE_URDF)
        parent = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "gripper_link")
        assert body > 0 and model.body_parentid[body] == parent
        assert model.body_jntnum[body] == 0
        np.testing.assert_allclose(model.body_pos[body], xyz, atol=1e-12)
        same = min(np.abs(model.body_quat[body] - s * expected_quat).max() for s in (1, -1))
        assert same < 1e-9

    def test_it_is_the_default_arms_end_effector_by_name(self, so101: So101) -> None:
        arm = load_arm(so101.urdf, ee=EE_URDF)
        assert (arm.ee, arm.ee_kind, arm.dof) == (EE_URDF, "body", 5)
        assert arm.source == so101.urdf


def copy_urdf(tmp_path: Path, so101: So101, rename: dict[int, str], name: str = "robot") -> Path:
    """The URDF as ``tmp_path/NAME.urdf`` (away from its meshes), mesh filename i replaced by
    rename[i] % (the original filename)."""
    tree = ET.parse(so101.urdf)
    for i, mesh in enumerate(tree.getroot().iter("mesh")):
        if i in rename:
            mesh.set("filename", rename[i] % mesh.get("filename"))
    path = tmp_path / f"{name}.urdf"
    tree.write(path)
    return path


class TestMeshPaths:
    def test_package_and_absolute_paths_are_found_on_the_search_path(
        self, tmp_path: Path, so101: So101
    ) -> None:
        count = sum(1 for _ in ET.parse(so101.urdf).getroot().iter("mesh"))
        rename = {
            i: "package://so101/%s" if i % 2 else "/no/such/machine/so101/%s" for i in range(count)
        }
        moved = copy_urdf(tmp_path, so101, rename)
        with pytest.raises(ModelError, match="not found"):
            compile_urdf(moved)
        found = compile_urdf(moved, mesh_path=[so101.urdf.parent.parent])
        original = compile_urdf(so101.urdf)
        np.testing.assert_array_equal(found.mesh_vertnum, original.mesh_vertnum)
        np.testing.assert_array_equal(found.geom_dataid, original.geom_dataid)
        np.testing.assert_allclose(found.mesh_vert, original.mesh_vert)

    def test_a_meshes_tail_is_looked_for_below_each_folder(self, tmp_path: Path) -> None:
        (tmp_path / "pkg" / "meshes").mkdir(parents=True)
        mesh = tmp_path / "pkg" / "meshes" / "a.stl"
        mesh.write_bytes(b"")
        other = tmp_path / "other"
        other.mkdir()
        assert find_mesh("package://pkg/meshes/a.stl", [other, tmp_path]) == mesh
        assert find_mesh("/home/someone/ws/src/pkg/meshes/a.stl", [tmp_path]) == mesh
        assert find_mesh("file:///home/someone/pkg/meshes/a.stl", [tmp_path]) == mesh
        assert find_mesh(f"file://{mesh}", []) == mesh
        assert find_mesh("meshes/a.stl", [tmp_path / "pkg"]) == mesh
        assert find_mesh(str(mesh), []) == mesh
        assert find_mesh("package://pkg/meshes/b.stl", [tmp_path]) is None

    def test_a_missing_mesh_is_one_line_naming_it(self, tmp_path: Path, so101: So101) -> None:
        count = sum(1 for _ in ET.parse(so101.urdf).getroot().iter("mesh"))
        here = {i: f"{so101.urdf.parent}/%s" for i in range(count)}
        # mesh 5: a collision mesh (each part has its visual, which MuJoCo drops, then this)
        moved = copy_urdf(tmp_path, so101, {**here, 5: "assets/gone_%s"})
        assert load_arm(copy_urdf(tmp_path, so101, here, "whole"), ee=EE_URDF).dof == 5
        with pytest.raises(ModelError) as err:
            load_arm(moved, ee=EE_URDF)
        message = str(err.value)
        assert "\n" not in message
        assert message.startswith(f"{moved}: mesh file 'assets/gone_assets/")
        assert "mesh_path" in message


class TestBadUrdf:
    def test_malformed_xml_is_one_line_naming_the_file(self, tmp_path: Path) -> None:
        path = tmp_path / "broken.urdf"
        path.write_text('<robot name="r"><link name="a"></robot>')
        with pytest.raises(ModelError) as err:
            load_arm(path)
        message = str(err.value)
        assert "\n" not in message
        assert message.startswith(f"{path}: not a URDF MuJoCo can read: XML parse error")

    def test_a_missing_file_names_it(self, tmp_path: Path) -> None:
        with pytest.raises(ModelError, match=r"gone.urdf: no such URDF file"):
            load_arm(tmp_path / "gone.urdf")

    def test_an_arm_without_the_fixed_link_names_the_bodies(self, so101: So101) -> None:
        with pytest.raises(ModelError, match=r"no site or body named 'tool0'.*gripper_frame_link"):
            load_arm(so101.urdf, ee="tool0")


def test_a_moving_link_does_not_collide_with_its_static_parent(so101: So101) -> None:
    """The base link is welded to the world, so MuJoCo's parent filter would let its collision
    meshes touch the shoulder's at the joint; at the zero pose nothing of the arm touches."""
    spec = urdf_spec(so101.urdf)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
    for exclude in list(spec.excludes):
        spec.delete(exclude)
    bare = spec.compile()
    data = mujoco.MjData(bare)
    mujoco.mj_forward(bare, data)
    base = mujoco.mj_name2id(bare, mujoco.mjtObj.mjOBJ_BODY, "base_link")
    assert any(base in bare.geom_bodyid[data.contact.geom[i]] for i in range(data.ncon))
