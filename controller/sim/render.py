"""Pictures of a reach: an offscreen MuJoCo render of a pose with the target marked, and a plot
of the joints commanded and simulated against time with the end-effector error.

MuJoCo picks its OpenGL backend when it is first imported, so the render runs in a child
Python process: MUJOCO_GL=egl first, then osmesa (or only the backend that MUJOCO_GL names).
The plot needs matplotlib (the ``plot`` extra), imported only when a plot is asked for.
"""

from __future__ import annotations

import copy
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from reachctl.controller.errors import ReachctlError
from reachctl.controller.model.arm import Arm
from reachctl.controller.sim.report import Report

BACKENDS = ("egl", "osmesa")
GL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 (EGL) or libosmesa6 (OSMesa)"
"""The Debian packages that give MuJoCo an offscreen OpenGL (Mesa's software renderer)."""
TARGET_RGBA = (0.1, 0.9, 0.2, 0.85)
CAMERA_DISTANCE = 1.1
"""Camera distance in units of the model's extent."""
RENDER_TIMEOUT = 120.0
"""Seconds a render may take before it counts as failed."""
DPI = 100
"""Dots per inch of the plots."""


class RenderError(ReachctlError):
    """No picture could be made: no working OpenGL, or a plotting library missing."""


def write_png(path: Path, rgb: np.ndarray) -> None:
    """Write an (H, W, 3) uint8 image as an 8-bit RGB PNG."""
    img = np.ascontiguousarray(rgb, dtype=np.uint8)
    height, width = img.shape[:2]
    rows = np.concatenate([np.zeros((height, 1), np.uint8), img.reshape(height, -1)], axis=1)

    def chunk(kind: bytes, body: bytes) -> bytes:
        return (
            struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
        )

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    Path(path).write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
        + chunk(b"IEND", b"")
    )


def render_pose(
    arm: Arm,
    qpos: np.ndarray,
    target: np.ndarray | None,
    path: str | Path,
    *,
    width: int = 800,
    height: int = 600,
) -> Path:
    """Render ``arm``'s scene at ``qpos`` to a PNG with ``target`` (3,) marked.

    ``qpos`` is the model's whole qpos (nq,) or the chain's values (dof,), others at home.

    Raises RenderError, naming what each OpenGL backend said, when none works.
    """
    out = Path(path)
    if not out.parent.is_dir():
        raise RenderError(f"{out}: no folder {out.parent} to write the picture in")
    values = np.asarray(qpos, dtype=float)
    full = values if values.shape == (arm.model.nq,) else arm.qpos(arm.check_q(values))
    if width < 16 or height < 16 or width > 8192 or height > 8192:
        raise RenderError(f"picture size {width}×{height} is out of range (16..8192 pixels)")
    model = copy.copy(arm.model)
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    asked = os.environ.get("MUJOCO_GL", "").strip().lower()
    errors = []
    with tempfile.TemporaryDirectory(prefix="reachctl-render-") as tmp:
        request, picture = _write_request(Path(tmp), model, full, target, width, height)
        for backend in (asked,) if asked else BACKENDS:
            error = _render_in_child(backend, request, picture)
            if error is None:
                shutil.move(picture, out)
                return out
            errors.append(f"MUJOCO_GL={backend}: {error}")
    raise RenderError(
        "no OpenGL for offscreen rendering (" + "; ".join(errors) + f"); install {GL_PACKAGES}"
    )


def _write_request(
    folder: Path,
    model: mujoco.MjModel,
    qpos: np.ndarray,
    target: np.ndarray | None,
    width: int,
    height: int,
) -> tuple[Path, Path]:
    """Save the model and a render request in ``folder``; the request and the picture's path."""
    model_file = folder / "model.mjb"
    mujoco.mj_saveModel(model, str(model_file), None)
    request = folder / "request.json"
    picture = folder / "picture.png"
    request.write_text(
        json.dumps(
            {
                "model": str(model_file),
                "qpos": qpos.tolist(),
                "target": None if target is None else np.asarray(target, dtype=float).tolist(),
                "width": width,
                "height": height,
                "out": str(picture),
            }
        )
    )
    return request, picture


def _render_in_child(backend: str, request: Path, picture: Path) -> str | None:
    """Run the request in a child Python with ``MUJOCO_GL=backend``; None when the picture is
    made, else what went wrong."""
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend in BACKENDS:
        env["PYOPENGL_PLATFORM"] = backend
    try:
        done = subprocess.run(
            [sys.executable, "-m", "reachctl.controller.sim.render", str(request)],
            env=env,
            capture_output=True,
            text=True,
            timeout=RENDER_TIMEOUT,
        )
    except subprocess.TimeoutExpired:
        return f"no picture within {RENDER_TIMEOUT:g} s"
    if done.returncode == 0 and picture.is_file():
        return None
    lines = [ln for ln in done.stderr.strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit {done.returncode}"


def _render_child(request_file: str) -> None:
    """Render one picture as a render_pose request asks (runs in the child process)."""
    request = json.loads(Path(request_file).read_text())
    model = mujoco.MjModel.from_binary_path(request["model"])
    data = mujoco.MjData(model)
    data.qpos[:] = request["qpos"]
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(model, camera)
    camera.distance = CAMERA_DISTANCE * float(model.stat.extent)
    target = request["target"]
    if target is not None:
        centre = np.asarray(model.stat.center, dtype=float)
        offset = np.asarray(target) - centre
        camera.lookat[:] = centre + 0.5 * offset
        camera.distance = max(float(camera.distance), 3.0 * float(np.linalg.norm(offset)))
    renderer = mujoco.Renderer(model, request["height"], request["width"])
    try:
        renderer.update_scene(data, camera)
        scene = renderer.scene
        if target is not None and scene.ngeom < scene.maxgeom:
            radius = max(0.012, 0.025 * float(model.stat.extent))
            mujoco.mjv_initGeom(
                scene.geoms[scene.ngeom],
                int(mujoco.mjtGeom.mjGEOM_SPHERE),
                np.array([radius, 0.0, 0.0]),
                np.asarray(target, dtype=float),
                np.eye(3).ravel(),
                np.asarray(TARGET_RGBA, dtype=np.float32),
            )
            scene.ngeom += 1
        pixels = renderer.render()
    finally:
        renderer.close()
    write_png(Path(request["out"]), pixels)


def pyplot() -> Any:
    """matplotlib.pyplot, drawing off screen (Agg); RenderError without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RenderError("--plot needs matplotlib: pip install 'reachctl[plot]'") from None
    return plt


def save_figure(fig: Any, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (PNG, DPI dots per inch) and close it."""
    out = Path(path)
    try:
        fig.savefig(out, dpi=DPI)
    finally:
        pyplot().close(fig)
    return out


def save_verdict_figure(fig: Any, path: str | Path, title: str, report: Report) -> Path:
    """Title ``fig`` with ``title`` and the validation's verdict (PASS, or FAIL and the
    reasons), lay it out and write it to ``path`` (save_figure)."""
    verdict = "PASS" if report.ok else "FAIL: " + ", ".join(report.reasons)
    fig.suptitle(f"{title}  {verdict}".strip())
    fig.tight_layout()
    return save_figure(fig, path)


def plot_run(
    report: Report, path: str | Path, *, title: str = "", pos_tol: float | None = None
) -> Path:
    """Plot the joints commanded (dashed) and simulated (solid) and the end-effector error.

    ``report`` must come from a validation with ``keep_trace``.
    """
    if report.trace is None:
        raise RenderError("the report has no trace: validate with keep_trace=True to plot it")
    plt = pyplot()
    trace = report.trace
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(9, 7), sharex=True, gridspec_kw={"height_ratios": [3, 2]}
    )
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, name in enumerate(report.joint_names):
        colour = colours[k % len(colours)]
        top.plot(trace.times, trace.q_cmd[:, k], "--", color=colour, linewidth=1.0)
        top.plot(trace.times, trace.q_sim[:, k], "-", color=colour, linewidth=1.5, label=name)
    top.set_ylabel("joint position (rad)")
    top.legend(loc="best", fontsize="small", ncol=2, title="solid: simulated, dashed: commanded")
    bottom.plot(trace.times, 1e3 * trace.pos_err, color="k", label="position error")
    if pos_tol is not None:
        bottom.axhline(1e3 * pos_tol, color="tab:red", linestyle=":", label="tolerance")
    bottom.set_ylabel("end-effector error (mm)")
    bottom.set_xlabel("time (s)")
    if np.any(trace.rot_err > 0):
        twin = bottom.twinx()
        twin.plot(trace.times, trace.rot_err, color="tab:purple", linewidth=1.0)
        twin.set_ylabel("orientation error (rad)", color="tab:purple")
    for axis in (top, bottom):
        axis.axvline(trace.motion_end, color="0.5", linewidth=0.8)
        axis.grid(alpha=0.3)
    bottom.legend(loc="upper right", fontsize="small")
    return save_verdict_figure(fig, path, title, report)


if __name__ == "__main__":
    _render_child(sys.argv[1])
