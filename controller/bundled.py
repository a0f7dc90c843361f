"""Where the bundled arms (models/) and configurations (config/) live, in a checkout or a wheel,
and where the shared scenes (arms reachctl did not write, such as MuJoCo Menagerie's) are found."""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
SCENES_ENV = "REACHCTL_SCENES"
"""The environment variable that names the shared scenes folder."""
SHARED_SCENES = {
    # name: (scene file below the scenes folder, end effector)
    "wx250s": ("trossen_wx250s/scene.xml", "wx250s/gripper_link"),
    "iiwa14": ("kuka_iiwa_14/scene.xml", "attachment_site"),
}
"""The shared arms that tests and benchmarks use by name."""


def _data_dir(name: str) -> Path:
    installed = _PACKAGE / "_bundled" / name
    return installed if installed.is_dir() else _PACKAGE.parent / name


def models_dir() -> Path:
    """The folder of bundled MJCF arms: one folder per arm with ``NAME.xml`` and ``scene.xml``."""
    return _data_dir("models")


def config_dir() -> Path:
    """The folder of bundled TOML configurations and task suites."""
    return _data_dir("config")


def bundled_models() -> dict[str, Path]:
    """Bundled arm name -> its scene file, sorted by name."""
    root = models_dir()
    if not root.is_dir():
        return {}
    return {
        scene.parent.name: scene
        for scene in sorted(root.glob("*/scene.xml"))
        if (scene.parent / f"{scene.parent.name}.xml").is_file()
    }


def scenes_dir(fallback: Path | None = None) -> Path:
    """The shared scenes folder: $REACHCTL_SCENES if set, else ``fallback``, else
    ``shared/scenes`` beside the project: beside the checkout this package runs from, or, for
    an installed package, beside the current folder (which may not exist)."""
    env = os.environ.get(SCENES_ENV)
    if env:
        return Path(env)
    if fallback is not None:
        return fallback
    in_checkout = not (_PACKAGE / "_bundled").is_dir()
    project = _PACKAGE.parent if in_checkout else Path.cwd()
    return project.parent / "shared" / "scenes"


def shared_scene(name: str) -> tuple[Path, str]:
    """(scene file, end effector) of a shared arm named in ``SHARED_SCENES``."""
    scene, ee = SHARED_SCENES[name]
    return scenes_dir() / scene, ee


SHARED_CLIP = "cmu_example.bvh"
"""The shared motion-capture clip that tests and benchmarks read (CMU skeleton, 31 joints)."""


def shared_mocap(name: str = SHARED_CLIP) -> Path:
    """A clip of the shared motion-capture folder, ``mocap`` beside the shared scenes folder
    (see scenes_dir); the file may not exist."""
    return scenes_dir().parent / "mocap" / name
