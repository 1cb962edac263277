"""saucepan measure arrangement: nearest-neighbour distances and the largest gaps inside the surface, in particle
spacings, on arrangements whose answers are known (a lattice: 1; uniform random points: the Poisson median
(3 ln 2 / (4 pi n))^(1/3) = 0.549 n^(-1/3); a lattice block with a hole: the distance across the hole)."""

import numpy as np
import pytest

from saucepan import _core
from saucepan.measure import arrangement_of_points, nearest_distances

H = 0.0005  # particle spacing [m]


def lattice(n, spacing=H, origin=0.01):
    g = origin + spacing * (np.arange(n) + 0.5)
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)


def test_nearest_distances_of_a_lattice_and_of_random_points():
    assert np.allclose(nearest_distances(lattice(20), reach=2 * H), H)
    rng = np.random.default_rng(3)
    n, side = 40 ** 3, 0.02
    x = rng.uniform(0, side, (n, 3))
    spacing = side / 40  # the lattice spacing of the same density
    d = nearest_distances(x, reach=3 * spacing)
    inner = np.all((x > 3 * spacing) & (x < side - 3 * spacing), axis=1)  # away from the box's faces
    assert np.median(d[inner]) / spacing == pytest.approx((3 * np.log(2) / (4 * np.pi)) ** (1 / 3), rel=0.02)
    # ... and each is the brute-force nearest distance
    for k in rng.integers(0, n, 100):
        brute = np.sort(np.linalg.norm(x - x[k], axis=1))[1]
        assert d[k] == pytest.approx(brute) if brute <= 3 * spacing else d[k] == np.inf


def test_queries_farther_than_the_reach_are_infinite():
    x = lattice(4)
    q = np.array([[0.0, 0.0, 0.0], x[0] + [0.0, 0.0, 0.2 * H]])
    d = nearest_distances(x, q, reach=H)
    assert d[0] == np.inf and d[1] == pytest.approx(0.2 * H)


def test_arrangement_finds_a_hole_in_a_block():
    x = lattice(24)
    c = x.mean(0)
    holed = x[np.abs(x - c).max(1) > 2 * H]  # a hole 4 spacings wide in the middle (64 particles gone)
    full = arrangement_of_points(x, H)
    got = arrangement_of_points(holed, H)
    assert full.particles == len(x) and got.particles == len(x) - 64
    assert full.nn_median == pytest.approx(1.0) and full.nn_p05 == pytest.approx(1.0)
    assert full.gap_max < 0.9 and full.gap_over_1 == 0.0  # a lattice's widest gap: half a cube diagonal, 0.87
    # the hole's centre is 2.6 spacings from the nearest particle (offsets 2.5, 0.5, 0.5); on half-spacing voxels
    # the farthest lies within a quarter diagonal of it
    assert 2.6 - 0.45 < got.gap_max <= np.sqrt(2.5 ** 2 + 0.5) + 1e-9
    assert got.gap_over_1 > 0.0 and got.nn_median == pytest.approx(1.0)


def test_measure_arrangement_of_a_bake(tmp_path):
    """A real bake through the command line: the JSON and the Python function agree, fresh emission lies close to
    the emission lattice, and bad input is one line with exit 2."""
    import json

    from saucepan.measure import arrangement
    from tests.bake.test_measure import plate_scene
    from tests.helpers import run_cli

    p, _ = plate_scene(tmp_path, frames=6)
    out = tmp_path / "bake"
    assert run_cli("bake", p, "--out", out, "--threads", "1").returncode == 0
    rows = arrangement(out)
    assert [r.frame for r in rows] == [2, 3, 4, 5, 6]  # frame 1 (t = 0) holds no particle yet
    assert all(r.particles > 1 for r in rows)
    assert 0.6 < rows[-1].nn_median <= 1.05  # a few steps after emission, near the emission lattice's 1.0
    r = run_cli("measure", "arrangement", out, "--json", "--frames", "5:6")
    assert r.returncode == 0, r.stderr
    j = json.loads(r.stdout)
    assert [x["frame"] for x in j["frames"]] == [5, 6]
    assert j["frames"][1]["nn_median"] == pytest.approx(rows[-1].nn_median)
    r = run_cli("measure", "arrangement", out)
    assert r.returncode == 0 and r.stdout.strip().splitlines()[-1].split()[0] == "6"
    for args, words in ((("measure", "arrangement", tmp_path / "none"), "no such bake folder"),
                        (("measure", "arrangement", out, "--frames", "x"), "--frames: must be")):
        r = run_cli(*args)
        assert r.returncode == 2 and words in r.stderr and r.stderr.count("\n") == 1, r.stderr
