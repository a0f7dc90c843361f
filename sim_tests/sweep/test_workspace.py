"""Workspace maps: the grid, Yoshikawa's measure against a hand-worked 2-link case and MuJoCo's
Jacobian, the joint-limit margin, the map the same on local processes and a Dask cluster, and
its picture checked by pixels."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reachctl.controller.cluster.executor import make_executor
from reachctl.controller.cluster.work import execute
from reachctl.controller.errors import InputError
from reachctl.controller.model.arm import load_arm
from reachctl.controller.model.kinematics import jacobian_batch
from reachctl.controller.sweep.grid import Grid
from reachctl.controller.sweep.rigs import RigSpec
from reachctl.controller.sweep.workspace import (
    WorkspaceMap,
    WorkspaceSpec,
    assemble,
    limit_margin,
    manipulability,
    workspace_work,
)
from sim_tests.mujoco_truth import mujoco_kinematics

L1, L2 = 0.30, 0.25
"""planar2's links (models/planar2: link2 at 0.3 m from link1, the ee site 0.25 m on)."""


def planar_map(
    executor: str = "local", jobs: int = 1, address: str | None = None, **options: object
) -> WorkspaceMap:
    spec, rig = RigSpec(model="planar2", servo="xm430_w350").resolved()
    grid = options.pop("grid", ["-0.6:0.6:0.1", "-0.6:0.6:0.1", "0.1"])
    ws = WorkspaceSpec(spec, Grid.parse(grid), chunk=20, **options)  # type: ignore[arg-type]
    done = execute(workspace_work(ws), make_executor(executor, jobs, address))
    return assemble(ws, done.chunks, rig.arm.joint_names)


class TestGrid:
    def test_axes_include_the_stop_on_a_step_and_points_run_in_c_order(self) -> None:
        grid = Grid.parse(["0:0.3:0.1", "-0.1:0.1:0.1", "0.2"])
        assert grid.shape == (4, 3, 1) and grid.size == 12
        points = grid.points()
        assert np.allclose(points[:3], [[0, -0.1, 0.2], [0, 0, 0.2], [0, 0.1, 0.2]])
        assert np.allclose(points[-1], [0.3, 0.1, 0.2])
        assert np.array_equal(grid.points(5, 9), points[5:9])

    @pytest.mark.parametrize(
        ("axes", "message"),
        [
            (["0:1", "0", "0"], "--grid x: expected START:STOP:STEP or one value"),
            (["0", "0:1:0", "0"], "--grid y: STEP must be positive"),
            (["0", "0", "1:0:0.1"], "--grid z: STOP 0 is below START 1"),
            (["0", "a:b:c", "0"], "--grid y: expected"),
            (["0", "0", "nan"], "--grid z: values must be finite"),
            (["0:100:0.001", "0:100:0.001", "0"], "more than 5000000; take a coarser step"),
        ],
    )
    def test_bad_axes_are_refused(self, axes: list[str], message: str) -> None:
        with pytest.raises(InputError, match=message):
            Grid.parse(axes)


class TestMeasures:
    @settings(max_examples=50, deadline=None)
    @given(st.floats(-2.6, 2.6), st.floats(-2.6, 2.6))
    def test_manipulability_of_two_links_is_l1_l2_sin_q2(self, q1: float, q2: float) -> None:
        arm = load_arm("planar2")
        jac = jacobian_batch(arm, np.array([[q1, q2]]))[:, :3]
        assert manipulability(jac)[0] == pytest.approx(L1 * L2 * abs(np.sin(q2)), abs=1e-12)

    def test_manipulability_matches_mujocos_jacobian(self) -> None:
        arm = load_arm("arm6")
        rng = np.random.default_rng(3)
        q = rng.uniform(arm.lower, arm.upper, (8, arm.dof))
        data = mujoco.MjData(arm.model)
        expected = []
        for row in q:
            full = mujoco_kinematics(arm, row, data)[3]
            expected.append(np.sqrt(np.linalg.det(full @ full.T)))
        ours = manipulability(jacobian_batch(arm, q))
        assert np.allclose(ours, expected, rtol=1e-9, atol=1e-15)
        position = manipulability(jacobian_batch(arm, q)[:, :3])
        assert np.all(position > 0)  # six joints span the three position rows

    def test_limit_margin_is_the_nearest_limit(self) -> None:
        arm = load_arm("planar2")  # both joints within ±2.6 rad
        q = np.array([[0.0, 2.5], [-2.45, 0.0], [0.0, 0.0]])
        assert np.allclose(limit_margin(arm, q), [0.1, 0.15, 2.6])


class TestMap:
    def test_reached_points_lie_in_the_annulus_and_q_puts_the_tip_there(self) -> None:
        wmap = planar_map()
        radius = np.linalg.norm(wmap.points[:, :2], axis=1)
        assert wmap.points.shape == (169, 3) and wmap.q.shape == (169, 2)
        # |q2| <= 2.6 rad keeps the tip 0.155 m out; |q1| <= 2.6 leaves the back to the elbow
        angle = np.abs(np.arctan2(wmap.points[:, 1], wmap.points[:, 0]))
        inside = (radius < L1 + L2 - 1e-3) & (radius > 0.16) & (angle < 2.5)
        assert not wmap.reached[radius > L1 + L2 + 1e-6].any()
        assert not wmap.reached[radius < 0.15].any()
        assert wmap.reached[inside].all()
        q2 = wmap.q[wmap.reached, 1]
        hand = L1 * L2 * np.abs(np.sin(q2))
        assert np.allclose(wmap.manipulability[wmap.reached], hand, atol=1e-9)
        assert np.all(wmap.pos_err[wmap.reached] <= 1e-4)
        tip = load_arm("planar2")
        pos = [
            L1 * np.array([np.cos(a), np.sin(a)]) + L2 * np.array([np.cos(a + b), np.sin(a + b)])
            for a, b in wmap.q[wmap.reached]
        ]
        assert np.allclose(pos, wmap.points[wmap.reached, :2], atol=1e-4)
        assert np.all(wmap.limit_margin[wmap.reached] >= 0) and tip.dof == 2

    def test_the_same_map_on_local_processes_and_a_dask_cluster(self, dask_address: str) -> None:
        grid = ["-0.5:0.5:0.25", "-0.5:0.5:0.25", "0.1"]
        one = planar_map(grid=list(grid), validate=True)
        two = planar_map("local", 2, grid=list(grid), validate=True)
        dask = planar_map("dask", 2, dask_address, grid=list(grid), validate=True)
        assert one.outcome is not None and "pass" in one.outcome
        for other in (two, dask):
            for key in ("reached", "q", "pos_err", "manipulability", "limit_margin", "outcome"):
                assert np.array_equal(getattr(one, key), getattr(other, key)), key
            for key in ("peak_effort_ratio", "hold_torque", "hold_ratio"):
                assert np.array_equal(getattr(one, key), getattr(other, key), equal_nan=True)

    def test_the_picture_colours_reached_points_and_greys_the_rest(self, tmp_path: Path) -> None:
        matplotlib = pytest.importorskip("matplotlib")
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from reachctl.controller.sweep.picture import DPI, UNREACHED, map_figure

        wmap = planar_map()
        fig = map_figure(wmap, "planar2")
        path = tmp_path / "map.png"
        fig.savefig(path, dpi=DPI)
        ax = fig.axes[0]
        pixels = plt.imread(path)[:, :, :3]
        height = pixels.shape[0]

        def colour(x: float, y: float) -> np.ndarray:
            px, py = ax.transData.transform((x, y))
            return pixels[round(float(height - py)), round(float(px))]

        grey = np.array(UNREACHED)
        assert np.allclose(colour(0.6, 0.6), grey, atol=0.02)  # 0.85 m from the base
        assert np.allclose(colour(0.0, 0.0), grey, atol=0.02)  # inside the inner hole
        reached = colour(0.4, 0.0)  # |sin q2| large: high on the colour scale
        assert not np.allclose(reached, grey, atol=0.05)
        assert reached[1] > 0.5 and reached[2] < 0.5  # viridis' yellow-green top
        assert len(fig.axes) == 2  # the slice and its colour bar
        plt.close(fig)
