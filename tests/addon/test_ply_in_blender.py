"""mesh_####.ply read by real Blenders' own PLY importers (Blender 4.5 as the bpy module in .venv-bpy, Debian's
Blender 3.4): the same vertices, in the same order, and triangles as saucepan.meshio reads, with outward normals by
Blender's own signed volume; Blender 4.5 keeps vx, vy, vz and mix_<label> as float point attributes, Blender 3.4's
importer (the io_mesh_ply add-on) keeps the geometry only."""

import json

import numpy as np
import pytest

from saucepan import _core
from saucepan.meshio import read_ply_with_properties

from tests.addon.test_addon import BLENDER, BPY_PYTHON, blender_env, run
from tests.helpers import ROOT

SCRIPT = ROOT / "tests" / "addon" / "blender" / "read_ply.py"
H = 0.001  # particle spacing [m]


@pytest.fixture(scope="module")
def mesh(tmp_path_factory):
    """A bake-like mesh_0001.ply: a particle ball of radius 8 mm moving at (0.1, 0, -0.2) m/s, mixed 30:70."""
    tmp = tmp_path_factory.mktemp("ply")
    g = np.arange(-0.008, 0.008 + H, H) + H / 2
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = x[np.linalg.norm(x, axis=1) < 0.008] + 0.02
    n = len(x)
    mix = np.tile(np.float32([0.3, 0.7]), (n, 1))
    _core.write_surface(str(tmp / "surface_0001.vdb"), x, np.tile([0.1, 0.0, -0.2], (n, 1)), mix, ["Ho", "My"],
                        H / 2, H, 1.2 * H)
    _core.write_mesh(str(tmp / "surface_0001.vdb"), str(tmp / "mesh_0001.ply"), labels=["Ho", "My"])
    v, t, props = read_ply_with_properties(tmp / "mesh_0001.ply")
    p = v[t] - v.mean(0)
    volume = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6  # divergence theorem [m^3]
    return tmp / "mesh_0001.ply", v, t, props, volume


def blender_reads(mesh, tmp_path, command):
    ply, v, t, props, volume = mesh
    out = tmp_path / "read.json"
    run([*command, SCRIPT, "--", ply, out], blender_env(tmp_path))
    got = json.loads(out.read_text())
    assert got["result"] == ["FINISHED"] and got["matrix_is_identity"]
    assert (got["vertices"], got["polygons"], got["sides"]) == (len(v), len(t), [3])
    assert np.allclose(np.load(f"{out}.npy"), v, atol=1e-9)  # every vertex where meshio has it, in its order [m]
    assert got["volume"] == pytest.approx(volume, rel=1e-4) and got["volume"] > 0  # Blender: the normals point out
    assert got["non_manifold_edges"] == 0
    return got, out


def test_blender_45_imports_the_mesh_and_its_vertex_attributes(mesh, tmp_path):
    assert BPY_PYTHON.is_file(), "./run test sets up .venv-bpy with the bpy module"
    got, out = blender_reads(mesh, tmp_path, [BPY_PYTHON])
    assert got["blender"].startswith("4.5")
    props = mesh[3]
    assert set(got["float_point_attributes"]) == {"vx", "vy", "vz", "mix_Ho", "mix_My"}
    for name in got["float_point_attributes"]:
        assert np.allclose(np.load(f"{out}.{name}.npy"), props[name], atol=1e-7), name
    assert np.allclose(np.load(f"{out}.mix_My.npy"), 0.7, atol=1e-6)
    assert np.allclose(np.load(f"{out}.vz.npy"), -0.2, atol=1e-6)


def test_blender_34_imports_the_mesh(mesh, tmp_path):
    got, _ = blender_reads(mesh, tmp_path, [BLENDER, "-b", "--factory-startup", "--python-exit-code", "1",
                                            "--python"])
    assert got["blender"].startswith("3.4")
