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
    active = _core.write_surface(str(path), x, v, mix, ["Ho", "My"], VOXEL, H, 1.2 * H, half_width=3.0)["active_voxels"]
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
