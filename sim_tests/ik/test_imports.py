"""Commands that do not solve never load numba or the compiled kernels; a solve does."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sim_tests.conftest import CONFIGS

PROBE = """
import sys
from reachctl.controller.cli.main import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print("numba" in sys.modules, "reachctl.controller.ik.kernel" in sys.modules)
"""


def loaded(*argv: str) -> str:
    """What a fresh interpreter has imported after ``reachctl argv``: "numba kernel" flags."""
    run = subprocess.run(
        [sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=300
    )
    return run.stdout.strip().splitlines()[-1]


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["fk", "desk4", "--q", "0.1", "0.2", "0.3", "0.4"],
        ["config", str(CONFIGS / "arm6.toml")],
        ["scan", "--port", "/dev/reachctl-no-such-port", "--baud", "57600"],
        ["sim-servo", "--help"],
    ],
    ids=["help", "fk", "config", "scan", "sim-servo"],
)
def test_commands_that_do_not_solve_do_not_load_the_kernels(argv: list[str]) -> None:
    assert loaded(*argv) == "False False"


def test_a_solve_loads_them() -> None:
    assert (
        loaded("solve", "arm6", "--target", "0.2", "0.0", "0.2", "--method", "dls") == "True True"
    )
