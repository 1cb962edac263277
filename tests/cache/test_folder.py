"""The bake folder (saucepan.cache.folder) holds only what its bake.json lists as the bake's: a user's own files
beside a bake, or named like a bake's but listed by no bake.json, survive bakes, --overwrite and Free Bake (the
issue: --overwrite deleted a user's files), and a damaged bake.json is never overwritten."""

import pytest

from saucepan.cache import MANIFEST, clear_bake, listed_files, read_manifest
from saucepan.errors import InputError

from tests.helpers import bake_scene as scene, run_cli, write_scene


def seed(folder, names):
    """User files at @a names (relative paths) in @a folder; returns {name: content}."""
    files = {}
    for n in names:
        p = folder / n
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(f"the user's own {n}".encode())
        files[n] = p.read_bytes()
    return files


def intact(folder, files):
    return {n: (folder / n).read_bytes() if (folder / n).exists() else None for n in files} == files


@pytest.mark.parametrize("names", [
    ["checkpoints/mine.txt", "checkpoints/frame_0007.ckpt", "surface_9999.vdb", "notes.txt"],  # the issue's case
    ["particles_0001.vdb"],
    ["mesh_0002.ply", "mesh_0002.vdb", "surface_0002.ply"],  # a mesh file of ours, and two names of nobody's
    ["checkpoints/frame_0001.ckpt"],
])
def test_overwrite_into_a_folder_without_bake_json_touches_nothing(tmp_path, names):
    """Files named like a bake's but listed by no bake.json are somebody else's: refused even with --overwrite,
    before anything is written or deleted."""
    p = write_scene(tmp_path, scene(frames=3))
    out = tmp_path / "out"
    files = seed(out, names)
    before = sorted(x.relative_to(out) for x in out.rglob("*"))
    for extra in ([], ["--overwrite"], ["--resume"]):
        r = run_cli("bake", p, "--out", out, *extra)
        assert r.returncode == 2 and "no bake.json lists" in r.stderr and "Traceback" not in r.stderr, r.stderr
        bakelike = [n for n in names if n in ("checkpoints/frame_0007.ckpt", "surface_9999.vdb", "particles_0001.vdb",
                                              "mesh_0002.ply", "checkpoints/frame_0001.ckpt")]
        assert str(out) in r.stderr and f"holds {len(bakelike)} file(s)" in r.stderr and bakelike[0] in r.stderr
    assert intact(out, files) and sorted(x.relative_to(out) for x in out.rglob("*")) == before


def test_the_issues_user_files_beside_a_bake_json_survive_overwrite_and_free_bake(tmp_path):
    """The issue's folder, this time holding a bake of ours too: --overwrite (with this scene or another) refuses
    before touching anything, and clear_bake (the add-on's Free Bake) deletes the listed files only."""
    a = write_scene(tmp_path, scene(frames=2), "a.json")
    b = write_scene(tmp_path, scene(frames=2, blending="linear"), "b.json")
    out = tmp_path / "out"
    assert run_cli("bake", a, "--out", out).returncode == 0
    files = seed(out, ["checkpoints/mine.txt", "checkpoints/frame_0007.ckpt", "surface_9999.vdb", "notes.txt"])
    before = sorted(str(x.relative_to(out)) for x in out.rglob("*"))
    for p in (a, b):
        r = run_cli("bake", p, "--out", out, "--overwrite")
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "holds 2 file(s) named like a bake's" in r.stderr and "no bake.json lists" in r.stderr, r.stderr
        assert sorted(str(x.relative_to(out)) for x in out.rglob("*")) == before and intact(out, files)
    ours = listed_files(out, read_manifest(out))
    deleted = clear_bake(out)
    assert set(ours) <= set(deleted) and intact(out, files)
    left = sorted(str(x.relative_to(out)) for x in out.rglob("*") if x.is_file())
    assert left == sorted(files), left


def test_a_folder_of_user_files_keeps_every_one_through_bake_overwrite_and_clear(tmp_path):
    """Bake into a folder that holds the user's files, --overwrite it with another scene, resume it, clear it
    (the add-on's Free Bake): the user's files are all still there, byte for byte, and ours are gone at the end."""
    a = write_scene(tmp_path, scene(frames=4, checkpoint_every=1), "a.json")
    b = write_scene(tmp_path, scene(frames=3, checkpoint_every=1, blending="linear"), "b.json")
    out = tmp_path / "out"
    files = seed(out, ["notes.txt", "checkpoints/mine.txt", "checkpoints/frame_0002.ckpt.bak", "surface_01.vdb",
                       "renders/surface_0001.vdb", "surface_0001.vdb.txt", ".hidden"])
    assert run_cli("bake", a, "--out", out, "--frames", "1:2").returncode == 0
    assert run_cli("bake", a, "--out", out, "--resume").returncode == 0
    assert read_manifest(out)["completed"] == [1, 2, 3, 4] and intact(out, files)
    assert len(list((out / "checkpoints").glob("frame_*.ckpt"))) == 2  # pruned to the last two, ours only
    r = run_cli("bake", b, "--out", out, "--overwrite")
    assert r.returncode == 0, r.stderr
    assert read_manifest(out)["completed"] == [1, 2, 3] and intact(out, files)
    assert not (out / "surface_0004.vdb").exists()  # frame 4 of the other scene's bake was ours: deleted
    deleted = clear_bake(out)
    assert intact(out, files) and (out / MANIFEST) in deleted
    left = sorted(str(x.relative_to(out)) for x in out.rglob("*") if x.is_file())
    assert left == sorted(files), left


def test_a_damaged_bake_json_is_not_overwritten(tmp_path):
    """An unreadable bake.json lists nothing, so --overwrite cannot tell the bake's files from the user's."""
    p = write_scene(tmp_path, scene(frames=2))
    out = tmp_path / "out"
    assert run_cli("bake", p, "--out", out).returncode == 0
    (out / MANIFEST).write_text("{ damaged")
    names = sorted(str(x.relative_to(out)) for x in out.rglob("*"))
    r = run_cli("bake", p, "--out", out, "--overwrite")
    assert r.returncode == 2 and "not a readable bake manifest" in r.stderr and "another folder" in r.stderr
    assert sorted(str(x.relative_to(out)) for x in out.rglob("*")) == names
    with pytest.raises(InputError):
        clear_bake(out)
