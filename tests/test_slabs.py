import numpy as np
import pytest

from lib.physics import slabs


@pytest.mark.parametrize("r", [0.4, 0.5, 3.0])
@pytest.mark.parametrize("yc", [2.0, 5.37, 7.5])
def test_slab_areas_sum_to_disk_area(r, yc):
    edges = np.linspace(-1, 12, 27)
    a = slabs.slab_areas([yc], [r], edges)
    assert a.shape == (1, 26)
    assert a.sum() == pytest.approx(np.pi * r ** 2, rel=1e-12)
    assert np.all(a >= -1e-15)


def test_half_disk_and_outside():
    a = slabs.slab_areas([0.0, 10.0], [1.0, 1.0], [0.0, 1.0, 2.0])
    assert a[0].sum() == pytest.approx(np.pi / 2)          # upper half inside
    assert a[1].sum() == 0.0                               # entirely above


def test_symmetric_split():
    a = slabs.slab_areas([1.0], [0.7], [0.0, 1.0, 2.0])
    assert a[0, 0] == pytest.approx(a[0, 1])


def test_hex_lattice_packing_fraction():
    # touching disks of diameter 1 on a triangular lattice: nu = pi / (2 sqrt 3)
    n_x, n_rows = 20, 40
    dy = np.sqrt(3) / 2
    ys = np.repeat(np.arange(n_rows) * dy, n_x)
    r = np.full(len(ys), 0.5)
    edges = np.array([10 * dy, 30 * dy])       # whole periods of the lattice, away from the ends
    area = slabs.slab_areas(ys, r, edges).sum()
    nu = area / (n_x * 1.0 * (edges[1] - edges[0]))
    assert nu == pytest.approx(np.pi / (2 * np.sqrt(3)), rel=1e-12)


def test_segment_fractions():
    edges = np.array([0.0, 1.0, 2.0, 3.0])
    g = slabs.segment_fractions([0.5, 2.5, 1.5, -1.0], [1.5, 0.5, 1.5, 0.5], edges)
    np.testing.assert_allclose(g[0], [0.5, 0.5, 0.0])
    np.testing.assert_allclose(g[1], [0.25, 0.5, 0.25])
    np.testing.assert_allclose(g[2], [0.0, 1.0, 0.0])      # horizontal: in its own slab
    np.testing.assert_allclose(g[3], [1 / 3, 0.0, 0.0])    # part below the range dropped
