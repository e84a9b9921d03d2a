"""Reference paths: analytic derivatives against finite differences, shapes of the thesis paths."""

from __future__ import annotations

import numpy as np
import pytest
from finite_differences import jacobian_fd

from avoidance import Circle, Clipped, Hold, Line, Polygon, Sequence, Wall, thesis_reference
from controllers import scenarios
from robots.errors import InvalidParameter


def _check_derivatives(path, times, tol=1e-5):
    for t in times:
        _, v, a = path.sample(t)
        v_fd = jacobian_fd(lambda x: path.sample(x[0])[0], np.array([t]), eps=1e-6)[:, 0]
        a_fd = jacobian_fd(lambda x: path.sample(x[0])[1], np.array([t]), eps=1e-6)[:, 0]
        np.testing.assert_allclose(v, v_fd, atol=tol * max(1.0, np.abs(v).max()))
        np.testing.assert_allclose(a, a_fd, atol=tol * max(1.0, np.abs(a).max()))


def test_circle_matches_spec_and_its_derivatives():
    c = scenarios.PLANAR_CIRCLE
    assert c.duration == pytest.approx(np.pi / 4)
    np.testing.assert_allclose(c.start, [0.75, 0.0, 0.0])
    p, v, _ = c.sample(np.pi / 16)  # a quarter loop: the top of the circle, moving -x
    np.testing.assert_allclose(p, [0.5, 0.25, 0.0], atol=1e-12)
    np.testing.assert_allclose(v, [-2.0, 0.0, 0.0], atol=1e-12)  # 2 m/s, counter-clockwise
    _check_derivatives(c, np.linspace(0.01, c.duration - 0.01, 23))
    tilted = Circle((0, 0, 1), 0.1, 3.0, axes=((0, 1, 0), (0, 0, 1)), start_angle=0.4, direction=-1)
    _check_derivatives(tilted, np.linspace(0.05, 2.0, 17))
    assert np.allclose(tilted.sample(0.3)[0][0], 0.0)  # stays in its plane x = 0


def test_diamond_matches_spec():
    d = scenarios.PLANAR_DIAMOND
    assert d.length == pytest.approx(4 * 0.3 * np.sqrt(2))
    assert d.duration == pytest.approx(10.0)
    for k, corner in enumerate([(0.5, 0.3, 0), (0.2, 0, 0), (0.5, -0.3, 0), (0.8, 0, 0)]):
        np.testing.assert_allclose(d.position(2.5 * (k + 1) - 1e-12), corner, atol=1e-9)
    _, v, a = d.sample(1.0)
    np.testing.assert_allclose(v, [-0.12, 0.12, 0.0], atol=1e-12)  # 0.12 m/s per axis
    np.testing.assert_array_equal(a, 0.0)
    _check_derivatives(d, [0.3, 1.7, 3.1, 6.2, 9.4])


@pytest.mark.parametrize("timing", ["quintic", "trapezoidal", "linear"])
def test_line_timings(timing):
    line = Line((0, 0, 0), (0.3, -0.1, 0.2), 1.5, timing=timing)
    np.testing.assert_allclose(line.position(0.0), [0, 0, 0])
    np.testing.assert_allclose(line.position(1.5), [0.3, -0.1, 0.2])
    _check_derivatives(line, [0.1, 0.2, 0.55, 0.9, 1.3, 1.45])
    if timing == "quintic":
        _, v0, a0 = line.sample(0.0)
        np.testing.assert_allclose(v0, 0.0, atol=1e-12)
        np.testing.assert_allclose(a0, 0.0, atol=1e-12)


def test_hold_and_sequence_and_outside_the_time_range():
    ref = thesis_reference(scenarios.PLANAR_CIRCLE, 2.0)
    assert ref.duration == pytest.approx(2.0 + np.pi / 4)
    p, v, _ = ref.sample(1.0)
    np.testing.assert_allclose(p, [0.75, 0, 0])
    np.testing.assert_array_equal(v, 0.0)
    _, v, _ = ref.sample(2.0)  # the velocity steps to full speed at t_hold
    np.testing.assert_allclose(v, [0.0, 2.0, 0.0], atol=1e-12)
    p_end, v_end, _ = ref.sample(10.0)
    np.testing.assert_allclose(p_end, [0.75, 0, 0], atol=1e-12)
    np.testing.assert_array_equal(v_end, 0.0)
    with pytest.raises(InvalidParameter, match="starts where the previous ends"):
        Sequence([Hold((0, 0, 0), 1.0), Hold((1, 0, 0), 1.0)])


def test_clipped_path_is_the_thesis_avoided_path():
    clipped = Clipped(scenarios.PLANAR_CIRCLE, [Wall((1, 0, 0), 0.3)])
    ts = np.linspace(0, np.pi / 4, 2001)
    p, v, a = clipped.sample_many(ts)
    ref, _, _ = scenarios.PLANAR_CIRCLE.sample_many(ts)
    np.testing.assert_allclose(p[:, 0], np.maximum(ref[:, 0], 0.3))
    np.testing.assert_allclose(p[:, 1], ref[:, 1])
    on_wall = ref[:, 0] < 0.3
    assert np.abs(p[on_wall, 1]).max() == pytest.approx(0.15, abs=1e-3)  # SPEC 6.1: |y| <= 0.15
    np.testing.assert_array_equal(v[on_wall, 0], 0.0)
    np.testing.assert_array_equal(a[on_wall, 0], 0.0)


def test_bad_paths_are_invalid_parameters():
    with pytest.raises(InvalidParameter, match="radius"):
        Circle((0, 0, 0), -0.1, 1.0)
    with pytest.raises(InvalidParameter, match="axes"):
        Circle((0, 0, 0), 0.1, 1.0, axes=((1, 0, 0), (1, 1, 0)))
    with pytest.raises(InvalidParameter, match="omega"):
        Circle((0, 0, 0), 0.1, float("nan"))
    with pytest.raises(InvalidParameter, match="vertices"):
        Polygon([(0, 0, 0)], 1.0)
    with pytest.raises(InvalidParameter, match="speed"):
        Polygon([(0, 0, 0), (1, 0, 0)], 0.0)
    with pytest.raises(InvalidParameter, match="timing"):
        Line((0, 0, 0), (1, 0, 0), 1.0, timing="cubic")
