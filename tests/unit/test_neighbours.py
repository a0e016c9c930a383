"""Cell list against brute force."""
import numpy as np
import pytest

from parsw.kernels.neighbours import bin_particles, cell_grid, count_pairs_brute, count_pairs_cells


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("cell_over_radius", [0.3, 1.0, 2.5])
def test_pair_count_matches_brute_force(dim, cell_over_radius):
    rng = np.random.default_rng(3)
    n = 600
    x = rng.uniform(-5, 20, n)
    y = rng.uniform(0, 7, n) if dim == 2 else np.zeros(n)
    radius = 1.1
    cell = cell_over_radius * radius
    x0, y0, nx, ny = cell_grid(x, y, cell)
    start, index = bin_particles(x, y, x0, y0, cell, nx, ny)
    assert sorted(index) == list(range(n))
    n_owned = 400
    assert count_pairs_cells(x, y, n_owned, radius, x0, y0, cell, nx, ny, start, index) == \
        count_pairs_brute(x, y, n_owned, radius)
