"""evalio_node's conversion: a cloud passed as it came and one copied into evalio's layout
give the pipeline the same points, times and grid."""

import numpy as np
import pytest

from lidartune_ros.data import point_time

evalio = pytest.importorskip('lidartune_ros.pipelines.evalio')
if evalio.evalio_pipelines is None:
    pytest.skip('needs the evalio wheel (lidartune_ros[pipelines])', allow_module_level=True)

STAMP = 1_700_000_000_123_456_789


def _sweep(times_s: np.ndarray) -> np.ndarray:
    """A 16-ring sweep fired column by column, in evalio_node's layout."""
    rng = np.random.default_rng(0)
    points = np.zeros(len(times_s), evalio.STANDARD)
    for name in ('x', 'y', 'z', 'intensity'):
        points[name] = rng.uniform(-20, 20, len(points))
    points['t'], points['ring'] = times_s, np.arange(len(points)) % 16
    return points


def _copied(points: np.ndarray) -> np.ndarray:
    """The same points in another layout (an extra field): the copying path."""
    dtype = np.dtype(evalio.STANDARD.descr + [('reflectivity', '<u2')])
    out = np.zeros(len(points), dtype)
    for name in points.dtype.names:
        out[name] = points[name]
    return out


def _seen(points: np.ndarray) -> tuple:
    values = {n: t.default for n, t in evalio.tunables('kiss').items()}
    pipeline = evalio.EvalioPipeline('kiss', evalio.GEOMETRY, values)
    times, why = point_time.point_times(points, STAMP)
    assert not why
    scan = pipeline.measurement(points, point_time.absolute_times_ns(times, STAMP), STAMP)
    got = np.array([(p.x, p.y, p.z, p.intensity, p.t.to_nsec(), p.row, p.col)
                    for p in scan.points])
    return scan.stamp.to_nsec(), got, (pipeline.rows, pipeline.columns)


@pytest.mark.parametrize('times_s', [np.linspace(-0.1, 0.0, 1600),   # stamped at the end
                                     np.linspace(0.0, 0.1, 1600)],   # at the start
                         ids=['stamp-at-end', 'stamp-at-start'])
def test_a_cloud_as_it_came_and_a_copied_one_give_the_same_scan(times_s):
    points = _sweep(times_s.astype(np.float32))
    stamp, got, grid = _seen(points)
    stamp_copy, want, grid_copy = _seen(_copied(points))
    start = STAMP + round(float(points['t'].astype(np.float64).min()) * 1e9)
    assert stamp == stamp_copy == start  # the sweep's start
    assert grid == grid_copy == (16, 100)
    np.testing.assert_allclose(got[:, :4], want[:, :4], atol=1e-6)
    assert got[:, 4].min() == 0 and got[:, 4].max() == pytest.approx(1e8, abs=20)
    np.testing.assert_allclose(got[:, 4], want[:, 4], atol=20)  # ns: float32 rounding
    np.testing.assert_array_equal(got[:, 5:], want[:, 5:])
