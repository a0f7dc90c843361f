"""Fixtures shared by the test suite: the bundled arms and the shared Menagerie scenes."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from reachctl.controller import bundled
from reachctl.controller.bundled import SHARED_SCENES, bundled_models
from reachctl.controller.model.arm import Arm, load_arm

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "config"
"""The shipped configurations and task suites of this checkout (shared-scene paths in them
are relative to it, so tests read them here rather than from an installed copy)."""
BUNDLED = tuple(bundled_models())
REPORT_KEYS = {
    "ok",
    "failures",
    "final_pos_err",
    "final_rot_err",
    "settle_time",
    "max_tracking_err",
    "peak_effort_ratio",
    "contacts",
    "sim_time",
    "wall_time",
}
"""The keys every validation report's JSON must have."""


def shared_scene(name: str) -> Path:
    """The scene file of a shared arm; skips the test where the scenes are not on this machine."""
    path = bundled.shared_scene(name)[0]
    if not path.is_file():
        pytest.skip(f"shared scene {path} is absent (set REACHCTL_SCENES to its folder)")
    return path


def load_any(name: str) -> Arm:
    """A bundled arm by name, or a shared scene with its end effector."""
    if name in SHARED_SCENES:
        return load_arm(shared_scene(name), ee=SHARED_SCENES[name][1])
    return load_arm(name)


ALL_ARMS = (*BUNDLED, *SHARED_SCENES)


@pytest.fixture(params=ALL_ARMS)
def any_arm(request: pytest.FixtureRequest) -> Arm:
    """Every bundled arm and both shared scenes."""
    return load_any(request.param)


@dataclass(frozen=True)
class So101:
    """The shared SO-ARM101 twice, from one CAD model: its URDF and its MJCF scene."""

    urdf: Path
    scene: Path


@pytest.fixture
def so101() -> So101:
    """The shared SO-ARM101's files; skips the test where they are not on this machine."""
    folder = bundled.scenes_dir() / "so101"
    files = So101(folder / "so101_new_calib.urdf", folder / "scene.xml")
    for path in (files.urdf, files.scene):
        if not path.is_file():
            pytest.skip(f"shared scene {path} is absent (set REACHCTL_SCENES to its folder)")
    return files


def shared_clip() -> Path:
    """The shared motion-capture clip; skips the test where it is not on this machine."""
    path = bundled.shared_mocap()
    if not path.is_file():
        pytest.skip(
            f"shared clip {path} is absent (it is read from mocap/ beside the shared scenes"
            " folder, REACHCTL_SCENES)"
        )
    return path


@pytest.fixture(scope="session")
def dask_address() -> Iterator[str]:
    """The scheduler of a Dask LocalCluster of two single-threaded worker processes, started
    once for the session (as the cluster executor starts its own: Dask does not reschedule a
    job whose worker died, the executor's retries do)."""
    dask = pytest.importorskip("dask")
    distributed = pytest.importorskip("distributed")
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()
