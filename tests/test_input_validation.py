"""Bad input gets an ArmguardError naming the field, the value and what is valid; never a NaN."""

from __future__ import annotations

import numpy as np
import pytest
from fast import examples
from hypothesis import given, settings
from hypothesis import strategies as st

import robots
from robots import errors
from robots.analytic import crs_3dof, planar_2link
from robots.errors import ArmguardError, InvalidParameter
from robots.validate import as_scalar, as_vector

BAD_VECTORS = [
    ([np.nan, 0.0], "NaN"),
    ([np.inf, 0.0], "NaN or infinite"),
    ([0.0], "shape"),
    ([0.0, 0.0, 0.0, 0.0], "shape"),
    ([[0.0, 0.0]], "shape"),
    ("00", "finite float vector"),
    (None, "finite float vector"),
    (["a", "b"], "finite float vector"),
    ({"q1": 0.0}, "finite float vector"),
]


@pytest.mark.parametrize(("value", "match"), BAD_VECTORS)
@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda r, x: r.ee_position(x), "q"),
        (lambda r, x: r.ee_jacobian(x), "q"),
        (lambda r, x: r.mass_matrix(x), "q"),
        (lambda r, x: r.gravity(x), "q"),
        (lambda r, x: r.inverse_dynamics(x, [0, 0], [0, 0]), "q"),
        (lambda r, x: r.inverse_dynamics([0, 0], x, [0, 0]), "v"),
        (lambda r, x: r.inverse_dynamics([0, 0], [0, 0], x), "a"),
        (lambda r, x: r.forward_dynamics([0, 0], [0, 0], x), "tau"),
    ],
)
def test_robot_methods_reject_bad_vectors(planar, call, field, value, match):
    """The bad argument itself is blamed, by its name."""
    with pytest.raises(InvalidParameter, match=match) as info:
        call(planar, value)
    assert info.value.name == field
    assert str(info.value).startswith(f"{field}=") and "expected" in str(info.value)


@pytest.mark.parametrize(("value", "match"), BAD_VECTORS)
def test_closed_forms_reject_bad_vectors(value, match):
    for f in (planar_2link.fk, planar_2link.jacobian, planar_2link.mass_matrix):
        with pytest.raises(InvalidParameter, match=match):
            f(value)
    with pytest.raises(InvalidParameter):
        crs_3dof.coriolis([0, 0, 0], value)


def test_integers_and_lists_are_accepted(planar):
    np.testing.assert_allclose(planar.ee_position([0, 0]), [2.0, 0.0, 0.0])
    np.testing.assert_allclose(planar.gravity((0, 0)), [19.62, 4.905])
    np.testing.assert_allclose(planar_2link.fk(np.array([0, 0], dtype=np.int64)), [2, 0, 0])


def test_inputs_are_copied_not_aliased():
    q = np.zeros(2)
    out = as_vector("q", q, 2)
    out[0] = 1.0
    assert q[0] == 0.0


def test_as_scalar():
    assert as_scalar("kp", 100) == 100.0
    with pytest.raises(InvalidParameter, match=r"kp=-1 .* \(0, inf\]"):
        as_scalar("kp", -1, low=0.0, low_open=True)
    with pytest.raises(InvalidParameter, match="kp=0"):
        as_scalar("kp", 0, low=0.0, low_open=True)
    for bad in (np.nan, np.inf, "100", [1.0, 2.0], None):
        with pytest.raises(InvalidParameter):
            as_scalar("kp", bad)


@settings(max_examples=examples(300), deadline=None)
@given(
    values=st.lists(
        st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=0, max_size=40
    ),
    size=st.integers(0, 40),
    as_list=st.booleans(),
)
def test_the_fast_float_path_agrees_with_the_general_checks(values, size, as_list):
    """A float64 vector takes a fast path (up to 32 entries), lists and everything else the
    general one: the same verdict either way (a finite copy of the right length, or
    InvalidParameter naming the field), against numpy's isfinite."""
    given_value = values if as_list else np.array(values, dtype=float)
    ok = len(values) == size and bool(np.all(np.isfinite(values)))
    if ok:
        out = as_vector("q", given_value, size)
        np.testing.assert_array_equal(out, values)
        assert out.dtype == np.float64 and out is not given_value
    else:
        with pytest.raises(InvalidParameter, match="q="):
            as_vector("q", given_value, size)


@given(
    x=st.floats(allow_nan=True, allow_infinity=True), low=st.floats(-10, 10), low_open=st.booleans()
)
def test_the_fast_scalar_path_agrees_with_the_general_checks(x, low, low_open):
    ok = np.isfinite(x) and (x > low if low_open else x >= low) and x <= 100.0
    for value in (x, np.float64(x), np.array(x)):  # floats: the fast path; a 0-d array: not
        if ok:
            assert as_scalar("t", value, low=low, high=100.0, low_open=low_open) == x
        else:
            with pytest.raises(InvalidParameter, match="t="):
                as_scalar("t", value, low=low, high=100.0, low_open=low_open)


def test_force_frame_must_be_named():
    with pytest.raises(InvalidParameter, match="frame"):
        planar_2link.force_to_torque([0, 0], [1, 0], frame="base")
    with pytest.raises(InvalidParameter, match="reference"):
        robots.load("planar_2link").frame_jacobian([0, 0], "tool", "global")


def test_every_error_derives_from_the_root():
    classes = [getattr(errors, n) for n in errors.__all__]
    assert all(issubclass(c, ArmguardError) for c in classes)
    import avoidance
    import controllers

    assert avoidance.ArmguardError is controllers.ArmguardError is robots.ArmguardError
