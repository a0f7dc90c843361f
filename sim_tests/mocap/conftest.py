"""Fixtures of the motion-capture tests: the shared clip, and small clips written here."""

from __future__ import annotations

from pathlib import Path

import pytest

from reachctl.controller.mocap.bvh import read_bvh
from reachctl.controller.mocap.clip import Clip
from sim_tests.conftest import shared_clip


@pytest.fixture(scope="module")
def cmu() -> Clip:
    """The shared CMU clip (31 joints, 7 End Sites, 75 frames)."""
    return read_bvh(shared_clip())


def chain_bvh(
    channels: str,
    frames: list[str],
    *,
    child_offset: str = "1 0 0",
    child_channels: str = "0",
    root_offset: str = "0 0 0",
) -> str:
    """A single chain: Root (``channels``) -> Child (``child_channels``) -> End Site (0 1 0)."""
    return (
        f"""HIERARCHY
ROOT Root
{{
  OFFSET {root_offset}
  CHANNELS {channels}
  JOINT Child
  {{
    OFFSET {child_offset}
    CHANNELS {child_channels}
    End Site
    {{
      OFFSET 0 1 0
    }}
  }}
}}
MOTION
Frames: {len(frames)}
Frame Time: 0.01
"""
        + "\n".join(frames)
        + "\n"
    )


def write(tmp_path: Path, text: str, name: str = "clip.bvh") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path
