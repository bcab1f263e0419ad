"""Property tests of the Python API (hypothesis, derandomized and bounded so the suite stays
fast and the same on every run): round trips on random poses and errors, and array inputs
of every wrong kind answered with PdcalError or with the right answer, never a crash or a
silently wrong one."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

import pdcal
from pdcal import campaign

PROPS = settings(derandomize=True, max_examples=25, deadline=None, database=None)
GRID = pdcal.workspace_grid()
LO, HI = GRID.min(axis=0), GRID.max(axis=0)


@st.composite
def poses(draw: st.DrawFn, n_max: int = 6) -> np.ndarray:
    """Up to n_max poses inside the workspace box (mm, rad)."""
    n = draw(st.integers(1, n_max))
    u = draw(hnp.arrays(np.float64, (n, 5), elements=st.floats(0.0, 1.0)))
    return np.asarray(LO + u * (HI - LO))


seeds = st.integers(1, 10_000)


@PROPS
@given(poses(), seeds)
def test_fk_of_ik_is_the_pose(X: np.ndarray, seed: int) -> None:
    e = pdcal.random_errors(seed)
    r = pdcal.ik(X, errors=e)
    f = pdcal.fk(r.q, errors=e)
    np.testing.assert_allclose(f.X[:, :3], X[:, :3], atol=1e-7)
    np.testing.assert_allclose(f.X[:, 3:5], X[:, 3:5], atol=1e-9)
    np.testing.assert_allclose(f.X[:, 5], r.gamma, atol=1e-9)


@PROPS
@given(poses(), seeds)
def test_compensation_reaches_the_target(X: np.ndarray, seed: int) -> None:
    """Compensated commands, run on the machine with those errors, put the tool on target."""
    e = pdcal.random_errors(seed)
    targets = pdcal.tool_pose(_with_gamma(X))[:, :5]
    c = campaign.compensate(targets, errors=e)
    tool = pdcal.fk(c.q, errors=e).tool
    np.testing.assert_allclose(tool[:, :3], targets[:, :3], atol=1e-6)
    np.testing.assert_allclose(tool[:, 3:5], targets[:, 3:5], atol=1e-8)
    np.testing.assert_allclose(tool[:, 5], c.gamma, atol=1e-8)


def _with_gamma(X: np.ndarray) -> np.ndarray:
    """The nominal machine's full pose (x..beta and gamma) of X."""
    return np.column_stack([X, pdcal.ik(X).gamma])


# ---- array inputs ----------------------------------------------------------------------

X0 = GRID[::50_000][:6].copy()
Q0 = pdcal.ik(X0).q


@pytest.mark.parametrize("shape", [(3, 4), (3, 6), (2, 3, 5), (4,)])
def test_wrong_shapes_are_errors(shape: tuple[int, ...]) -> None:
    with pytest.raises(pdcal.PdcalError, match="poses"):
        pdcal.ik(np.zeros(shape))


@pytest.mark.parametrize("bad", [np.array([["a"] * 5]), np.array([[object()] * 5], dtype=object),
                                 X0.astype(complex), [[1, 2, 3], [4, 5]]], ids=["str", "object", "complex", "ragged"])
def test_non_numbers_are_errors(bad: object) -> None:
    with pytest.raises(pdcal.PdcalError, match="poses"):
        pdcal.ik(bad)  # type: ignore[arg-type]


def test_dtypes_and_orders_give_the_same_answer() -> None:
    ref = pdcal.ik(X0).q
    np.testing.assert_array_equal(pdcal.ik(np.asfortranarray(X0)).q, ref)
    wide = np.zeros((X0.shape[0] * 2, 10))
    wide[::2, ::2] = X0
    view = wide[::2, ::2]
    assert not view.flags.c_contiguous
    np.testing.assert_array_equal(pdcal.ik(view).q, ref)
    np.testing.assert_array_equal(pdcal.ik(X0.astype(np.float32)).q, pdcal.ik(X0.astype(np.float32).astype(float)).q)
    ints = np.rint(X0[:, :3]).astype(np.int64)
    Xi = np.column_stack([ints, np.zeros((len(X0), 2), dtype=np.int64)])
    np.testing.assert_array_equal(pdcal.ik(Xi).q, pdcal.ik(Xi.astype(float)).q)
    np.testing.assert_array_equal(pdcal.fk(np.asfortranarray(Q0)).X, pdcal.fk(Q0).X)


@PROPS
@given(st.integers(0, len(X0) - 1), st.integers(0, 4), st.sampled_from([np.nan, np.inf, -np.inf]))
def test_non_finite_values_name_the_row(row: int, col: int, value: float) -> None:
    for call, a in ((pdcal.ik, X0), (pdcal.fk, Q0), (lambda t: campaign.compensate(t), X0)):
        bad = a.copy()
        bad[row, col] = value
        with pytest.raises(pdcal.PdcalError, match=f"row {row} "):
            call(bad)


def test_empty_inputs_give_empty_answers() -> None:
    assert pdcal.ik(np.zeros((0, 5))).q.shape == (0, 5)
    assert pdcal.ik(np.zeros((0, 4))).q.shape == (0, 5)  # no rows: the column count does not matter
    assert pdcal.fk(np.zeros((0, 5))).X.shape[0] == 0
    assert campaign.compensate(np.zeros((0, 5))).q.shape == (0, 5)


@pytest.mark.parametrize("call", [
    lambda: campaign.random_configurations(10**9, 1),
    lambda: campaign.simulate(n_identify=10**9),
    lambda: pdcal.identifiability(n=10**9),
    lambda: pdcal.planning.plan(10**9, method="random", show_progress=False),
], ids=["random_configurations", "simulate", "identifiability", "plan"])
def test_huge_requests_are_errors(call: object) -> None:
    with pytest.raises(pdcal.PdcalError):
        call()  # type: ignore[operator]


def test_bad_errors_vectors_are_errors() -> None:
    for e in (np.zeros(43), np.full(44, np.nan), np.zeros((2, 44))):
        with pytest.raises(pdcal.PdcalError, match="error"):
            pdcal.ik(X0, errors=e)
