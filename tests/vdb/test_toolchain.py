"""The extension links Eigen, OpenMP and OpenVDB for real: a level set written by our module is read by another
program's reader (Debian's pyopenvdb under the system Python), and the parallel blend runs on several threads."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from saucepan import _core

SYSTEM_PYTHON = "/usr/bin/python3"


def test_versions():
    assert _core.openvdb_version().split(".")[0] >= "10"
    assert _core.eigen_version().startswith("3.")


def test_sphere_level_set_read_by_pyopenvdb(tmp_path):
    path = tmp_path / "sphere.vdb"
    active = _core.write_sphere_level_set(str(path), "surface", [0.1, 0.2, 0.3], 0.5, 0.02, 3.0)
    assert active > 1000
    assert _core.vdb_grid_names(str(path)) == ["surface"]
    assert not (tmp_path / "sphere.vdb.tmp").exists()  # written under a temporary name, then renamed
    script = f"""
import json, pyopenvdb as vdb
g = vdb.read({str(path)!r}, "surface")
acc = g.getConstAccessor()
xf = g.transform
def phi(p):
    return acc.getValue(xf.worldToIndexCellCentered(p))
print(json.dumps(dict(cls=str(g.gridClass), voxel=list(g.transform.voxelSize()), active=g.activeVoxelCount(),
    centre=phi((0.1, 0.2, 0.3)), surface=phi((0.6, 0.2, 0.3)), outside=phi((0.64, 0.2, 0.3)),
    background=g.background)))
"""
    r = subprocess.run([SYSTEM_PYTHON, "-c", script], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["cls"] == "level set"
    assert d["voxel"] == pytest.approx([0.02] * 3)
    assert d["active"] == active
    assert d["centre"] < 0  # negative inside (deep inside: clamped to -background)
    assert abs(d["surface"]) < 0.02  # zero crossing at the radius, within a voxel [m]
    assert d["outside"] > 0
    assert d["background"] == pytest.approx(3 * 0.02, rel=1e-6)  # half width 3 voxels, world units


def test_write_errors_are_os_errors(tmp_path):
    with pytest.raises(OSError, match="cannot write"):
        _core.write_sphere_level_set(str(tmp_path / "no" / "such" / "dir.vdb"), "s", [0, 0, 0], 1.0, 0.1)
    with pytest.raises(ValueError, match="radius must be > 0"):
        _core.write_sphere_level_set(str(tmp_path / "x.vdb"), "s", [0, 0, 0], -1.0, 0.1)


def _blend_many_in_subprocess(threads: int) -> tuple[int, bytes]:
    code = """
import sys, numpy as np
from saucepan import _core
b = _core.Blender([("Ho_b", 0.995, 6.88, 0.0842), ("My_b", 0.45, 28.9, 53.0)], _core.Model.by_name("nonlinear"))
a = np.random.default_rng(0).random((200000, 2))
sys.stdout.write(str(_core.openmp_max_threads()) + "\\n")
sys.stdout.flush()
sys.stdout.buffer.write(b.blend_many(a).tobytes())
"""
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    head, _, body = r.stdout.partition(b"\n")
    return int(head), body


def test_openmp_threads_give_identical_results():
    n1, one = _blend_many_in_subprocess(1)
    n2, two = _blend_many_in_subprocess(2)
    assert (n1, n2) == (1, 2)
    assert one == two and len(one) == 200000 * 3 * 8
    arr = np.frombuffer(two).reshape(-1, 3)
    assert np.all(np.isfinite(arr)) and np.all(arr[:, 0] > 0.44)
