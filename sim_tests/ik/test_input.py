"""Misuse of the IK interface raises a clear InputError; it never returns garbage."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from reachctl.controller.errors import InputError
from reachctl.controller.ik import MethodNotApplicable, Target, solve, solve_batch
from reachctl.controller.model.arm import load_arm


@pytest.fixture(scope="module")
def arm6():
    return load_arm("arm6")


@pytest.mark.parametrize(
    ("target", "message"),
    [
        ([0.1, np.nan, 0.2], "finite"),
        ([0.1, np.inf, 0.2], "finite"),
        ([0.1, 0.2], "3 numbers"),
        ([[0.1, 0.2, 0.3]], "3 numbers"),
        ("far away", "3 numbers"),
        ([1e308, 0.0, 0.0], r"out of range \(allowed: each coordinate within ±1000 m\)"),
        ([0.0, -1000.5, 0.0], "out of range"),
    ],
)
def test_bad_targets(arm6, target, message) -> None:
    with pytest.raises(InputError, match=message):
        solve(arm6, target)


def test_bad_orientations() -> None:
    with pytest.raises(InputError, match="zero"):
        Target.make([0.1, 0.0, 0.2], quat=[0, 0, 0, 0])
    with pytest.raises(InputError, match="4 numbers"):
        Target.make([0.1, 0.0, 0.2], quat=[1, 0, 0])
    with pytest.raises(InputError, match="orthonormal"):
        Target.make([0.1, 0.0, 0.2], rot=2 * np.eye(3))
    with pytest.raises(InputError, match="not both"):
        Target.make([0.1, 0.0, 0.2], quat=[1, 0, 0, 0], rot=np.eye(3))


def test_bad_options(arm6) -> None:
    with pytest.raises(InputError, match="unknown IK method 'newton'"):
        solve(arm6, [0.2, 0.0, 0.2], method="newton")
    with pytest.raises(InputError, match="6 joint values"):
        solve(arm6, [0.2, 0.0, 0.2], q0=[0.0, 0.0])
    with pytest.raises(InputError, match="finite"):
        solve(arm6, [0.2, 0.0, 0.2], q0=[0.0, np.nan, 0, 0, 0, 0])
    with pytest.raises(InputError, match="pos_tol"):
        solve(arm6, [0.2, 0.0, 0.2], pos_tol=0.0)
    with pytest.raises(InputError, match="rot_tol"):
        solve(arm6, [0.2, 0.0, 0.2], rot_tol=float("nan"))
    with pytest.raises(InputError, match="max_iter"):
        solve(arm6, [0.2, 0.0, 0.2], max_iter=0)
    with pytest.raises(InputError, match="time_limit"):
        solve(arm6, [0.2, 0.0, 0.2], time_limit=-1.0)


def test_a_method_that_does_not_apply_is_an_input_error(arm6) -> None:
    with pytest.raises(InputError) as info:
        solve(arm6, [0.2, 0.0, 0.2], method="analytic")
    assert isinstance(info.value, MethodNotApplicable)


def test_a_far_but_sane_target_is_unreachable_without_warnings(arm6) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = solve(arm6, [999.0, 0.0, 0.0], method="dls")
    assert result.status.value == "unreachable"


def test_q0_outside_the_limits_is_clipped_not_refused(arm6) -> None:
    q0 = arm6.upper + 1.0
    result = solve(arm6, [0.25, 0.1, 0.2], q0=q0)
    assert result.converged and arm6.within_limits(result.q)


def test_bad_batches(arm6) -> None:
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        solve_batch(arm6, np.zeros((4, 2)))
    with pytest.raises(InputError, match="finite"):
        solve_batch(arm6, np.full((2, 3), np.nan))
    with pytest.raises(InputError, match=r"\(2, 4\)"):
        solve_batch(arm6, np.zeros((2, 3)), np.ones((3, 4)))
    with pytest.raises(InputError, match="zero"):
        solve_batch(arm6, np.zeros((2, 3)), np.zeros((2, 4)))
    with pytest.raises(InputError, match="dls"):
        solve_batch(arm6, np.zeros((2, 3)), method="ccd")
    with pytest.raises(InputError, match="6"):
        solve_batch(arm6, np.zeros((2, 3)), q0=np.zeros(5))


@pytest.mark.parametrize("method", ["dls", "ccd", "fabrik"])
def test_a_repeated_solve_checks_its_start_and_answers_the_same(arm6, method) -> None:
    """A solve with the settings of the one before skips their checks (the quick path): it
    still refuses a bad start, takes any start the first would, and answers as the first."""
    target = Target.make([0.2, 0.1, 0.3])
    first = solve(arm6, target, None, method)
    again = solve(arm6, target, None, method)
    assert np.array_equal(first.q, again.q) and first.iterations == again.iterations
    for bad, message in ((np.zeros(5), "expected 6"), (np.full(6, np.nan), "finite")):
        with pytest.raises(InputError, match=message):
            solve(arm6, target, bad, method)
    read_only = arm6.mid.copy()
    read_only.setflags(write=False)
    strided = np.repeat(arm6.mid, 2)[::2]
    for start in (read_only, strided, arm6.mid.tolist()):
        assert np.array_equal(solve(arm6, target, start, method).q, first.q)
    far = solve(arm6, Target.make([5.0, 0.0, 0.0]), None, method)
    assert far.status.value == "unreachable"
