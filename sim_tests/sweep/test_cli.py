"""``reachctl workspace``, ``reachctl sweep`` and ``check --executor dask`` end to end: the
npz and the picture, clean JSON and piped output, a progress bar with rate and time left on a
terminal, resume, and every mistake one line with exit status 2 and no file written."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from reachctl.controller.cli.main import main
from sim_tests.conftest import CONFIGS
from sim_tests.sweep.test_design import VARY, write_sweep

GRID = ["--grid", "-0.6:0.6:0.2", "-0.6:0.6:0.2", "0.1"]
PLANAR = ["workspace", "planar2", "--servo", "xm430_w350", *GRID, "--jobs", "1"]


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    status = main(list(args))
    out, err = capsys.readouterr()
    return status, out, err


class TestWorkspace:
    def test_the_npz_the_picture_and_clean_json(
        self, capsys: pytest.CaptureFixture[str], tmp_path: Path
    ) -> None:
        pytest.importorskip("matplotlib")
        out_file, png = tmp_path / "map.npz", tmp_path / "map.png"
        grid = ["--grid", "-0.6:0.6:0.3", "-0.6:0.6:0.3", "0.1"]
        args = ["--validate", "--out", str(out_file), "--plot", str(png), "--json"]
        status, out, err = run(capsys, *PLANAR, *grid, *args)
        assert status == 0
        summary = json.loads(out)
        assert summary["points"] == 25 and summary["shape"] == [5, 5, 1]
        assert 0 < summary["reached"] < 25 and summary["executor"] == "local"
        assert "\r" not in err and f"wrote {out_file}" in err
        with np.load(out_file) as data:
            assert data["points"].shape == (25, 3) and data["q"].shape == (25, 2)
            for key in ("reached", "pos_err", "manipulability", "limit_margin", "outcome"):
                assert data[key].shape == (25,), key
            assert data["hold_torque"].shape == (25, 2)
            assert int(data["reached"].sum()) == summary["reached"]
            assert list(data["joint_names"]) == ["j1", "j2"]
            assert data["manipulability"][data["reached"]].max() <= 0.3 * 0.25 + 1e-12
            assert set(data["outcome"][~data["reached"]]) == {"unreachable"}
        assert png.stat().st_size > 10_000
        assert not out_file.with_suffix(".chunks.jsonl").exists()

    def test_text_and_a_progress_bar_on_a_terminal(
        self, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
    ) -> None:
        class Terminal(io.StringIO):
            def isatty(self) -> bool:
                return True

        terminal = Terminal()
        monkeypatch.setattr(sys, "stderr", terminal)
        status = main([*PLANAR, "--chunk", "7"])
        out = capsys.readouterr().out
        assert status == 0
        assert out.startswith("planar2: 49 points (7 × 7 × 1; x -0.600..+0.600")
        assert "reached" in out and "manipulability" in out
        bar = terminal.getvalue()
        assert "49/49" in bar and "pt/s" in bar and "<00:00" in bar  # rate, time left

    @pytest.mark.parametrize(
        ("args", "message"),
        [
            (["--grid", "0:1", "0", "0"], "--grid x: expected START:STOP:STEP or one value"),
            (["--grid", "0", "0:1:-1", "0"], "--grid y: STEP must be positive"),
            ([*GRID, "--quat", "0", "0", "0", "0"], "quat"),
            ([*GRID, "--resume"], "--resume continues the map of --out MAP.npz"),
            ([*GRID, "--chunk", "0"], "--chunk must be at least 1"),
            ([*GRID, "--jobs", "0"], "--jobs must be at least 1"),
        ],
    )
    def test_mistakes_are_one_line_and_write_nothing(
        self,
        capsys: pytest.CaptureFixture[str],
        tmp_path: Path,
        args: list[str],
        message: str,
    ) -> None:
        out = [] if "--resume" in args else ["--out", str(tmp_path / "map.npz")]
        status, out, err = run(capsys, "workspace", "planar2", *args, *out)
        assert status == 2 and out == ""
        assert err.count("\n") == 1 and message in err
        assert list(tmp_path.iterdir()) == []

    def test_without_dask_one_line_names_the_extra(self, tmp_path: Path) -> None:
        code = (
            "import sys; sys.modules['distributed'] = None; sys.modules['dask'] = None\n"
            "from reachctl.controller.cli.main import main\n"
            f"sys.exit(main({[*PLANAR, '--executor', 'dask']!r}))"
        )
        done = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path
        )
        assert done.returncode == 2, done.stderr
        assert done.stderr.strip().count("\n") == 0
        assert 'pip install "reachctl[cluster]"' in done.stderr and done.stdout == ""


class TestSweep:
    def test_a_table_of_variants_then_resume(
        self, capsys: pytest.CaptureFixture[str], tmp_path: Path
    ) -> None:
        path = write_sweep(tmp_path, VARY)
        results = tmp_path / "rows.jsonl"
        status, out, _ = run(capsys, "sweep", str(path), "--results", str(results), "-j", "2")
        assert status == 0
        lines = out.splitlines()
        assert lines[0] == "sweep: suite planar2-mini"
        assert lines[1].split()[:4] == ["variant", "expected", "pass", "unreachable"]
        assert lines[2].split()[:5] == ["length.link2=0.25", "payload=0", "3/3", "2", "1"]
        assert "on 2 local workers" in lines[-1]
        status, out, _ = run(
            capsys, "sweep", str(path), "--results", str(results), "--resume", "--json"
        )
        summary = json.loads(out)
        assert status == 0 and summary["resumed"] == 4 and summary["errors"] == 0
        assert [v["as_expected"] for v in summary["variants"]] == [3, 3, 3, 3]
        assert summary["variants"][1]["payload"] == 0.3

    @pytest.mark.parametrize(
        ("vary", "message"),
        [("size = [1]", "vary.size: unknown parameter"), ("", "")],
    )
    def test_a_bad_sweep_file_is_one_line(
        self, capsys: pytest.CaptureFixture[str], tmp_path: Path, vary: str, message: str
    ) -> None:
        path = write_sweep(tmp_path, vary, 'name = "x"' if not vary else 'suite = "suite.toml"')
        message = message or "sweep.suite: missing"
        results = tmp_path / "rows.jsonl"
        status, out, err = run(capsys, "sweep", str(path), "--results", str(results))
        assert status == 2 and out == "" and err.count("\n") == 1 and message in err
        assert not results.exists()


def test_check_on_a_dask_cluster(capsys: pytest.CaptureFixture[str], dask_address: str) -> None:
    suite = str(CONFIGS / "planar2_tasks.toml")
    status, out, _ = run(
        capsys, "check", suite, "--json", "--executor", "dask", "--address", dask_address
    )
    dask = json.loads(out)
    status_local, out_local, _ = run(capsys, "check", suite, "--json", "-j", "1")
    local = json.loads(out_local)
    assert status == status_local == 0
    assert dask["executor"] == "dask" and dask["jobs"] == 2 and local["executor"] == "local"
    assert [r["outcome"] for r in dask["results"]] == [r["outcome"] for r in local["results"]]
    strip = [{k: v for k, v in r["report"].items() if k != "wall_time"} for r in dask["results"]]
    assert strip == [
        {k: v for k, v in r["report"].items() if k != "wall_time"} for r in local["results"]
    ]
