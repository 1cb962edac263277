"""The surface files' level set, velocity and mixture, from particles placed by hand (docs/surfacing.md).

The surface is the isosurface of the particles' volume fraction, smoothed by a Gaussian of standard deviation
``smoothing_radius``; velocity and mix_<label> are the smoothed sums over the smoothed fraction. So a field that is
linear in space comes back exactly at the band's voxels, whatever the arrangement, and a mixture that changes from
particle to particle comes back as its local average, never as one particle's value (no blotches)."""

import numpy as np
import pytest

from saucepan import _core

from tests.vdb.test_cache import read_with_pyopenvdb

H = 0.0005        # particle spacing [m] (the preview scenes': cell 1 mm, 2 particles a cell across)
VOXEL = H / 2     # the default voxel size (cell_size / 4) [m]
SIGMA = 1.2 * H   # the default smoothing radius [m]


def lattice(lo, hi, spacing=H):
    """Particle centres on a lattice filling the box [lo, hi] [m], as a fill seeds them."""
    axes = [np.arange(a, b - 1e-12, spacing) + spacing / 2 for a, b in zip(lo, hi)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def surface(path, x, v=None, mix=None, labels=("A",)):
    n = len(x)
    v = np.zeros((n, 3)) if v is None else v
    mix = np.ones((n, 1), np.float32) if mix is None else mix
    return _core.write_surface(str(path), x, v, mix, list(labels), VOXEL, H, SIGMA)


def band(path, grid):
    """Positions [m] and values of ``grid`` at the surface file's voxels within one voxel of the zero crossing."""
    s = _core.read_level_set(str(path), "surface")
    g = _core.read_level_set(str(path), grid) if grid != "surface" else s
    assert np.array_equal(g.positions, s.positions)  # every grid is written on the level set's band
    keep = np.abs(s.values) <= s.voxel_size
    return s.positions[keep], g.values[keep]


def inside_columns(path, x_range, y_range):
    """The fraction of voxel columns (along z) over the rectangle that hold at least one voxel inside the surface."""
    p = _core.read_level_set(str(path), inside_only=True).positions
    sel = (p[:, 0] > x_range[0]) & (p[:, 0] < x_range[1]) & (p[:, 1] > y_range[0]) & (p[:, 1] < y_range[1])
    cols = {(round(a / VOXEL), round(b / VOXEL)) for a, b in p[sel][:, :2]}
    ix = [i for i in range(round(x_range[0] / VOXEL) - 1, round(x_range[1] / VOXEL) + 2)
          if x_range[0] < i * VOXEL < x_range[1]]  # voxel centres lie at whole multiples of the voxel size
    iy = [i for i in range(round(y_range[0] / VOXEL) - 1, round(y_range[1] / VOXEL) + 2)
          if y_range[0] < i * VOXEL < y_range[1]]
    return len(cols & {(i, j) for i in ix for j in iy}) / (len(ix) * len(iy))


def enclosed(path):
    """The volume the level set encloses [m^3] (its inside voxels)."""
    return _core.normal_deviation(str(path)).volume


def test_a_sheet_one_spacing_thick_still_shows(tmp_path):
    # one layer of particles, 10 x 10 mm: the level that keeps a thick body's volume would lose it, the local
    # level for thin parts keeps it (docs/surfacing.md); its middle 6 x 6 mm must be inside, without holes
    x = lattice([0.005, 0.005, 0.005], [0.015, 0.015, 0.005 + H])
    r = surface(tmp_path / "sheet.vdb", x)
    assert r.active_voxels > 0
    assert inside_columns(tmp_path / "sheet.vdb", (0.007, 0.013), (0.007, 0.013)) == 1.0
    # ... a little thicker than the particles' volume says (measured 1.37 times it, from the Gaussian's width); the
    # level that keeps a thick body's volume encloses none of it
    assert r.enclosed_volume == 0.0
    assert 1.0 < enclosed(tmp_path / "sheet.vdb") / r.particle_volume < 2.5


def test_a_sheet_overhanging_a_block_still_shows(tmp_path):
    # a 10 x 10 x 4 mm block with one layer of particles on its top face continuing 10 mm past its edge: the
    # block sets the volume-true level; the overhanging sheet must still be inside, without holes, from the block's
    # edge on (a local level that is not eroded left a 2 mm crack along the edge: 12% of these columns empty)
    block = lattice([0.005, 0.005, 0.005], [0.015, 0.015, 0.009])
    sheet = lattice([0.015, 0.005, 0.009 - H], [0.025, 0.015, 0.009])
    r = surface(tmp_path / "overhang.vdb", np.vstack([block, sheet]))
    assert inside_columns(tmp_path / "overhang.vdb", (0.0152, 0.023), (0.007, 0.013)) == 1.0
    assert 1.0 < enclosed(tmp_path / "overhang.vdb") / r.particle_volume < 1.3  # measured 1.15


@pytest.fixture(scope="module")
def slab():
    """A 20 x 20 x 6 mm slab of particles [m] and a random generator."""
    return lattice([0.01, 0.01, 0.01], [0.03, 0.03, 0.016]), np.random.default_rng(7)


def test_mixture_of_random_labels_is_smooth_on_the_surface(tmp_path, slab):
    # every particle pure A or pure B at random (the "labels" model's arrangement): each particle's own value is
    # 0 or 1, so a nearest-particle colour is a speckle of std 0.5. The smoothed mixture is its local average:
    # measured std 0.058 over the top face (20-30 particles under the Gaussian), 1st-99th percentile 0.33-0.64
    x, rng = slab
    lab = rng.integers(0, 2, len(x))
    mix = np.stack([lab == 0, lab == 1], 1).astype(np.float32)
    path = tmp_path / "labels.vdb"
    surface(path, x, mix=mix, labels=("A", "B"))
    pos, m = band(path, "mix_A")
    _, mb = band(path, "mix_B")
    assert np.allclose(m + mb, 1.0, atol=1e-5)  # the ratios of a point still sum to one
    top = (pos[:, 2] > 0.0155) & (np.abs(pos[:, 0] - 0.02) < 0.007) & (np.abs(pos[:, 1] - 0.02) < 0.007)
    assert top.sum() > 3000
    assert abs(m[top].mean() - (lab == 0).mean()) < 0.05
    assert m[top].std() < 0.1
    lo, hi = np.percentile(m, [1, 99])
    assert 0.25 < lo and hi < 0.75


def test_linear_mixture_and_velocity_come_back_exactly_on_the_surface(tmp_path, slab):
    # a mixture that changes linearly along x and a rigid rotation about the vertical axis through (0.02, 0.02):
    # a Gaussian-weighted average of a linear field over any arrangement is the field at the weighted mean
    # position, and on the top face that mean moves only down, along which neither field changes
    x, _ = slab
    a = (x[:, 0] - 0.01) / 0.02
    mix = np.stack([a, 1 - a], 1).astype(np.float32)
    omega = 5.0  # [rad/s]
    c = np.array([0.02, 0.02, 0.0])
    v = np.cross([0.0, 0.0, omega], x - c)  # [m/s]
    path = tmp_path / "linear.vdb"
    surface(path, x, v=v, mix=mix, labels=("A", "B"))
    pos, m = band(path, "mix_A")
    inner = (pos[:, 0] > 0.013) & (pos[:, 0] < 0.027)
    assert np.abs(m[inner] - (pos[inner, 0] - 0.01) / 0.02).max() < 1e-3
    # the velocity grid, read by Debian's pyopenvdb at the top face's band voxels
    top = np.nonzero((pos[:, 2] > 0.0155) & (np.abs(pos[:, 0] - 0.02) < 0.008) & (np.abs(pos[:, 1] - 0.02) < 0.008))[0]
    probe = pos[top[:: max(1, len(top) // 200)]]
    got = np.array(read_with_pyopenvdb(path, probe)["velocity"]["values"])
    want = np.cross([0.0, 0.0, omega], probe - c)
    assert np.abs(got - want).max() < 1e-3 * omega * 0.01  # 0.1% of the speed 1 cm from the axis
