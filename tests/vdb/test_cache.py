"""The bake's OpenVDB caches, read back by other programs' readers: Debian's pyopenvdb (system Python) for the
surface, OpenVDB's own vdb_print for the points."""

import json
import subprocess

import numpy as np
import pytest

from saucepan import _core

H = 0.001  # particle spacing [m]
R = 0.01   # sphere radius [m]
VOXEL = 0.0005


def particle_sphere():
    g = np.arange(-R, R + H, H) + H / 2
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = x[np.linalg.norm(x, axis=1) < R]  # particle centres seeded in the sphere, as a fill does
    return x + 0.05


def read_with_pyopenvdb(path, probe):
    probe = [tuple(float(a) for a in p) for p in probe]
    script = f"""
import json, pyopenvdb as vdb
grids, meta = vdb.readAll({str(path)!r})
out = {{}}
for g in grids:
    acc = g.getConstAccessor()
    vals = [acc.getValue(g.transform.worldToIndexCellCentered(p)) for p in {probe!r}]
    out[g.name] = dict(cls=str(g.gridClass), type=g.valueTypeName, voxel=list(g.transform.voxelSize()),
                       active=g.activeVoxelCount(), values=[list(v) if isinstance(v, tuple) else v for v in vals])
print(json.dumps(out))
"""
    r = subprocess.run(["/usr/bin/python3", "-c", script], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_surface_of_a_particle_sphere(tmp_path):
    x = particle_sphere()
    n = len(x)
    v = np.tile([0.1, 0.0, -0.2], (n, 1))
    mix = np.tile(np.array([0.25, 0.75], np.float32), (n, 1))
    path = tmp_path / "surface_0001.vdb"
    # the isosurface of the smoothed volume fraction that encloses the particles' volume: where it ends
    active = _core.write_surface(str(path), x, v, mix, ["Ho", "My"], VOXEL, H, 1.2 * H, half_width=3.0).active_voxels
    assert active > 1000
    c = np.array([0.05, 0.05, 0.05])
    rays = [np.array(d, float) / np.linalg.norm(d) for d in ([1, 0, 0], [0, -1, 0], [0, 0, 1], [1, 1, 0], [1, 1, 1])]
    radii = np.arange(R - 4 * VOXEL, R + 4 * VOXEL, VOXEL / 4)
    probe = [tuple(c)] + [tuple(c + d * r) for d in rays for r in radii]
    d = read_with_pyopenvdb(path, probe)
    assert set(d) == {"surface", "velocity", "mix_Ho", "mix_My"}
    s = d["surface"]
    assert s["cls"] == "level set" and s["type"] == "float"
    for g in d.values():
        assert g["voxel"] == pytest.approx([VOXEL] * 3)  # one transform for all
    assert s["values"][0] < 0  # negative inside
    phi = np.array(s["values"][1:]).reshape(len(rays), len(radii))
    for row in phi:
        i = np.nonzero(np.diff(np.sign(row)))[0]
        assert len(i) >= 1
        r0 = radii[i[0]] - row[i[0]] * (radii[i[0] + 1] - radii[i[0]]) / (row[i[0] + 1] - row[i[0]])
        assert abs(r0 - R) < VOXEL  # the zero crossing is within one voxel of the sphere
    near = [i for i, p in enumerate(probe) if abs(np.linalg.norm(np.array(p) - c) - R) < 1.5 * VOXEL]
    vel = [d["velocity"]["values"][i] for i in near]
    assert np.allclose(vel, [0.1, 0.0, -0.2], atol=1e-6)
    assert np.allclose([d["mix_My"]["values"][i] for i in near], 0.75)


def test_points_file_holds_every_particle(tmp_path):
    x = particle_sphere()
    n = len(x)
    path = tmp_path / "particles_0001.vdb"
    written = _core.write_points(str(path), x, np.zeros((n, 3)), np.ones((n, 1), np.float32),
                                 np.arange(n, dtype=np.uint64), ["My"], 0.002)
    assert written == n
    r = subprocess.run(["vdb_print", "-l", "-m", str(path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "Name: particles" in r.stdout and "ptdataidx" in r.stdout  # a PointDataGrid, as Houdini reads it
    # OpenVDB's own vdb_tool turns the points back into geometry: every particle, where we put it
    ply = tmp_path / "points.ply"
    r = subprocess.run(["vdb_tool", "-read", str(path), "-vdb2points", "-write", str(ply)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    data = ply.read_bytes()
    head, _, body = data.partition(b"end_header\n")
    assert f"element vertex {n}".encode() in head
    back = np.frombuffer(body[: n * 12], dtype="<f4").reshape(n, 3)
    key = lambda a: a[np.lexsort(a.T)]
    assert np.allclose(key(back), key(x.astype(np.float32)), atol=1e-6)
    assert not (tmp_path / "particles_0001.vdb.tmp").exists()


def test_unwritable_folder_is_a_clear_os_error(tmp_path):
    x = particle_sphere()[:10]
    with pytest.raises(OSError, match="cannot write"):
        _core.write_points(str(tmp_path / "missing" / "p.vdb"), x, np.zeros_like(x), np.ones((10, 1), np.float32),
                           np.arange(10, dtype=np.uint64), ["My"], 0.002)


# --- mesh_####.ply: the surface as triangles (docs/surfacing.md, Polygon output) -------------------------------------

def signed_volume(v, t, origin):
    """The volume a triangle mesh encloses, by the divergence theorem: the sum over its triangles of the signed
    volumes of the tetrahedra they span with @a origin, det[a - o, b - o, c - o] / 6 (positive when every face is
    counter-clockwise seen from outside) [m^3]."""
    p = v[t] - origin
    return np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6


def test_mesh_of_a_sphere_level_set_is_closed_outward_and_on_the_sphere(tmp_path):
    from saucepan.meshio import open_edges, read_ply_with_properties

    r, voxel, c = 0.003, 0.00025, np.array([0.01, 0.02, 0.03])
    _core.write_sphere_level_set(str(tmp_path / "s.vdb"), "surface", c.tolist(), r, voxel)
    counts = {}
    for a in (0.0, _core.MESH_ADAPTIVITY):
        ply = tmp_path / f"s_{a}.ply"
        w = _core.write_mesh(str(tmp_path / "s.vdb"), str(ply), a)
        assert ply.read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")
        v, t, props = read_ply_with_properties(ply)
        assert list(props) == ["x", "y", "z"] and w.properties == []  # the file has no velocity or mix grids
        assert (w.vertices, w.triangles) == (len(v), len(t)) and len(t) > 1000
        counts[a] = len(t)
        d = np.linalg.norm(v - c, axis=1)
        assert np.abs(d - r).max() < 0.15 * voxel  # every vertex on the sphere, to a fraction of a voxel
        assert open_edges(t) == (0, len(t) * 3 // 2)  # closed: every edge joins exactly two triangles
        assert len(np.unique(t)) == len(v)  # no vertex left over
        p = v[t]
        normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        assert (np.einsum("ij,ij->i", normal, p.mean(1) - c) > 0).all()  # every face points out of the sphere
        sphere = 4 / 3 * np.pi * r ** 3
        assert signed_volume(v, t, c) == pytest.approx(sphere, rel=0.01 if a == 0 else 0.03)
        assert signed_volume(v, t, np.zeros(3)) == pytest.approx(signed_volume(v, t, c), rel=1e-6)  # closed
    assert counts[_core.MESH_ADAPTIVITY] < 0.5 * counts[0.0]  # adaptivity merges flat-enough cells


def test_mesh_of_a_particle_sphere_carries_velocity_and_mix(tmp_path):
    from saucepan.meshio import open_edges, read_ply, read_ply_with_properties

    x = particle_sphere()
    n = len(x)
    v = np.tile([0.1, 0.0, -0.2], (n, 1))
    mix = np.tile(np.array([0.25, 0.75], np.float32), (n, 1))
    surface = tmp_path / "surface_0001.vdb"
    _core.write_surface(str(surface), x, v, mix, ["Ho", "My"], VOXEL, H, 1.2 * H, half_width=3.0)
    ply = tmp_path / "mesh_0001.ply"
    w = _core.write_mesh(str(surface), str(ply))
    assert w.properties == ["vx", "vy", "vz", "mix_Ho", "mix_My"]
    assert all(getattr(w, k) >= 0 for k in ("read_s", "mesh_s", "sample_s", "write_s"))
    verts, tris, props = read_ply_with_properties(ply)
    assert list(props) == ["x", "y", "z", "vx", "vy", "vz", "mix_Ho", "mix_My"]
    assert all(a.dtype == np.float32 and a.shape == (len(verts),) for a in props.values())
    # the uniform velocity and mixture of the particles, at every vertex (float32 sums of equal values)
    assert np.allclose(np.stack([props["vx"], props["vy"], props["vz"]], 1), [0.1, 0.0, -0.2], atol=1e-6)
    assert np.allclose(props["mix_Ho"], 0.25, atol=1e-6) and np.allclose(props["mix_My"], 0.75, atol=1e-6)
    v2, t2 = read_ply(ply)  # the plain reader reads the same mesh
    assert np.array_equal(v2, verts) and np.array_equal(t2, tris)
    assert open_edges(tris)[0] == 0
    c = np.full(3, 0.05)
    inside = _core.normal_deviation(str(surface)).volume  # tools::levelSetVolume of the same level set [m^3]
    assert signed_volume(verts, tris, c) == pytest.approx(inside, rel=0.05)
    assert np.abs(np.linalg.norm(verts - c, axis=1) - R).max() < 2 * VOXEL


def test_mesh_errors_are_clear(tmp_path):
    _core.write_sphere_level_set(str(tmp_path / "s.vdb"), "ls", [0, 0, 0], 0.003, 0.00025)
    with pytest.raises(OSError, match="has no grid 'surface'"):
        _core.write_mesh(str(tmp_path / "s.vdb"), str(tmp_path / "m.ply"))
    with pytest.raises(OSError, match="cannot read"):
        _core.write_mesh(str(tmp_path / "none.vdb"), str(tmp_path / "m.ply"), grid="ls")
    with pytest.raises(OSError, match="cannot write"):
        _core.write_mesh(str(tmp_path / "s.vdb"), str(tmp_path / "missing" / "m.ply"), grid="ls")
    with pytest.raises(ValueError, match=r"adaptivity: must be 0 to 1 \[-\], got 2"):
        _core.write_mesh(str(tmp_path / "s.vdb"), str(tmp_path / "m.ply"), 2.0, grid="ls")
    assert not list(tmp_path.glob("*.ply*"))


def test_mesh_of_an_empty_surface_is_an_empty_ply(tmp_path):
    from saucepan.meshio import read_ply_with_properties

    surface = tmp_path / "surface_0001.vdb"
    _core.write_surface(str(surface), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2), np.float32),
                        ["My", "Ho"], VOXEL, H, 1.2 * H)
    assert set(_core.vdb_grid_names(str(surface))) == {"surface", "velocity", "mix_My", "mix_Ho"}  # every grid
    w = _core.write_mesh(str(surface), str(tmp_path / "mesh_0001.ply"), labels=["My", "Ho"])
    assert (w.vertices, w.triangles) == (0, 0)
    v, t, props = read_ply_with_properties(tmp_path / "mesh_0001.ply")
    assert v.shape == (0, 3) and t.shape == (0, 3)
    assert list(props) == ["x", "y", "z", "vx", "vy", "vz", "mix_My", "mix_Ho"]  # the order asked for
    _core.write_mesh(str(surface), str(tmp_path / "mesh_0001.ply"))
    assert list(read_ply_with_properties(tmp_path / "mesh_0001.ply")[2])[3:] == ["vx", "vy", "vz", "mix_Ho",
                                                                                   "mix_My"]  # else sorted
    with pytest.raises(OSError, match="has no grid 'mix_Zz'"):
        _core.write_mesh(str(surface), str(tmp_path / "mesh_0001.ply"), labels=["Zz"])
