"""A wedge writes only what it owns: it refuses an --out that holds files no wedge.json lists (a fresh folder with a
user's variants/000_*.json, the source tree), a link on any path it would write or delete through (--overwrite
through a symlinked variant folder would delete another bake), and a comparison picture it did not draw; every
user file (a sentinel) survives. Bad --out folders (/proc, a path through a file, a symlink loop, a folder it cannot
write), wedge.json of the wrong shape or nested too deeply, too many variants or workers, the same variant twice and
an absurd --origin are one line and exit status 2 (never 70), all refused before Dask starts."""

import json
import os
import time

import pytest

from saucepan.wedge import new_result, save_result, wedge_from_scene

from tests.helpers import refused_in_process as refused
from tests.helpers import tiny_nozzle_scene, write_scene
from tests.wedge.test_front import make_wedge

VARY = "emitters[0].mixture.Ho=0,50"
SENTINEL = b"the user's own file\n"


@pytest.fixture
def scene(tmp_path):
    return write_scene(tmp_path, tiny_nozzle_scene(frame_end=3), "tiny.json")


def sentinel(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(SENTINEL)
    return path


def our_wedge(scene, out, vary=VARY):
    """A wedge folder of ours as a run leaves it before its first bake: wedge.json (this wedge's) and nothing else."""
    w = wedge_from_scene(scene, [vary])
    out.mkdir()
    save_result(out, new_result(w, out, None))
    return w


def fake_bake(folder):
    """Another bake's folder: bake.json and a frame file, as saucepan bake leaves them."""
    folder.mkdir()
    (folder / "bake.json").write_text(json.dumps({"format": "saucepan.bake/1", "status": "done", "completed": [1],
                                                  "frames": {"1": {}}, "checkpoints": [],
                                                  "settings": {"outputs": ["surface"]}}))
    return sentinel(folder / "surface_0001.vdb")


# --- data loss -------------------------------------------------------------------------------------------------

def test_overwrite_never_deletes_through_a_symlinked_variant_folder(capsys, tmp_path, scene):
    out = tmp_path / "w"
    our_wedge(scene, out, "emitters[0].mixture.Ho=10,20")  # another wedge: --overwrite would clear it
    frame = fake_bake(tmp_path / "other_bake")
    (out / "000_Ho10").symlink_to(tmp_path / "other_bake")
    line = refused(capsys, "wedge", scene, "--vary", VARY, "--out", out, "--overwrite")
    assert "000_Ho10 is a symbolic link" in line and str(out) in line
    assert frame.read_bytes() == SENTINEL and (tmp_path / "other_bake" / "bake.json").exists()
    assert (out / "wedge.json").exists()  # nothing of the old wedge was deleted either


@pytest.mark.parametrize("link", ["variants", "compare", "000_Ho0/bake.log", "000_Ho0/checkpoints"])
def test_a_link_anywhere_the_wedge_writes_is_refused(capsys, tmp_path, scene, link):
    out = tmp_path / "w"
    our_wedge(scene, out)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    keep = sentinel(elsewhere / "keep.txt")
    (out / link).parent.mkdir(parents=True, exist_ok=True)
    (out / link).symlink_to(elsewhere)
    line = refused(capsys, "wedge", scene, "--vary", VARY, "--out", out, "--resume")
    assert f"{link} is a symbolic link" in line
    assert keep.read_bytes() == SENTINEL and os.listdir(elsewhere) == ["keep.txt"]


def test_a_fresh_folder_holding_a_users_variant_file_is_refused(capsys, tmp_path, scene):
    out = tmp_path / "w"
    mine = sentinel(out / "variants" / "000_Ho0.json")
    line = refused(capsys, "wedge", scene, "--vary", VARY, "--out", out)
    assert "holds variants/" in line and "no wedge.json lists" in line and str(out) in line
    assert mine.read_bytes() == SENTINEL and sorted(os.listdir(out)) == ["variants"]


def test_a_source_tree_is_refused_and_nothing_is_written_there(capsys, tmp_path, scene):
    """As --out at the project root (a copy of its top: refused, a wedge there would write among the sources;
    the test never points a wedge at the real tree, which code without the refusal would bake into)."""
    tree = tmp_path / "project"
    for name in ("README.md", "pyproject.toml", "python/saucepan/__init__.py", "tests/test_x.py"):
        sentinel(tree / name)
    before = sorted(str(p.relative_to(tree)) for p in tree.rglob("*"))
    line = refused(capsys, "wedge", scene, "--vary", VARY, "--out", tree)
    assert "holds README.md and 3 more, which no wedge.json lists" in line and str(tree) in line
    assert sorted(str(p.relative_to(tree)) for p in tree.rglob("*")) == before
    assert (tree / "README.md").read_bytes() == SENTINEL


def test_files_a_wedge_folder_does_not_list_are_refused(capsys, tmp_path, scene):
    out = tmp_path / "w"
    our_wedge(scene, out)
    stray = sentinel(out / "variants" / "999_mine.json")
    line = refused(capsys, "wedge", scene, "--vary", VARY, "--out", out, "--resume")
    assert "variants/999_mine.json is not one of the wedge's variant files" in line
    stray.unlink()
    frame = sentinel(out / "000_Ho0" / "surface_0001.vdb")  # a bake would write over it: no bake.json lists it
    line = refused(capsys, "wedge", scene, "--vary", VARY, "--out", out, "--resume")
    assert "000_Ho0/surface_0001.vdb is no bake's" in line
    assert frame.read_bytes() == SENTINEL


@pytest.mark.parametrize("name", ["contact_sheet.png", "front.png"])
def test_compare_never_replaces_a_picture_wedge_json_does_not_list(capsys, tmp_path, name):
    out = make_wedge(tmp_path, (("000_points", ["particles"]),))
    mine = sentinel(out / "compare" / name)
    line = refused(capsys, "wedge", "compare", out)
    assert str(mine) in line and "wedge.json does not list it" in line
    assert mine.read_bytes() == SENTINEL


def test_compare_lists_its_pictures_and_replaces_only_those(tmp_path):
    from saucepan.wedge import compare

    out = make_wedge(tmp_path, (("000_points", ["particles"]),))
    compare(out)
    comp = json.loads((out / "wedge.json").read_text())["comparison"]
    assert comp["files"] == ["compare/contact_sheet.png", "compare/front.png"]
    first = (out / "compare" / "front.png").stat().st_mtime_ns
    time.sleep(0.01)
    compare(out)  # its own pictures: replaced
    assert (out / "compare" / "front.png").stat().st_mtime_ns > first


# --- bad --out folders: one line, exit 2 ----------------------------------------------------------------------

def test_bad_out_folders_are_one_line(capsys, tmp_path, scene):
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    for out, why in ((tmp_path / "a_file" / "w", "cannot"), (tmp_path / "loop", "loop"),
                     (tmp_path / "loop" / "w", ""), ("/proc/saucepan-wedge", "cannot"), ("/proc", "no wedge.json")):
        line = refused(capsys, "wedge", scene, "--vary", VARY, "--out", out)
        assert "--out" in line and why in line, (out, line)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder all the same")
def test_a_folder_it_cannot_write_is_one_line(capsys, tmp_path, scene):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        for out in (ro, ro / "w"):
            assert "cannot" in refused(capsys, "wedge", scene, "--vary", VARY, "--out", out)
    finally:
        ro.chmod(0o755)


def test_a_folder_whose_writes_fail_is_one_line(capsys, tmp_path, scene, monkeypatch):
    """As a read-only folder for a user who is not root (root writes there all the same): the run's first write in
    --out, its probe, fails with EACCES."""
    import pathlib

    out = tmp_path / "w"
    out.mkdir()
    real = pathlib.Path.write_bytes

    def denied(self, data):
        if self.parent == out:
            raise PermissionError(13, "Permission denied", str(self))
        return real(self, data)

    monkeypatch.setattr(pathlib.Path, "write_bytes", denied)
    line = refused(capsys, "wedge", scene, "--vary", VARY, "--out", out)
    assert f"--out {out}: cannot write a wedge folder there (Permission denied)" in line
    assert os.listdir(out) == []


# --- wedge.json of the wrong shape, or nested too deeply ------------------------------------------------------

@pytest.mark.parametrize("change, field", [
    (lambda r: r.update(variants="x"), "variants must be a list"),
    (lambda r: r.update(variants=[5]), "variants[0] must be an object"),
    (lambda r: r["variants"][0].update(bake=5), "variants[0].bake must be a text"),
    (lambda r: r["variants"][0].update(bake="../elsewhere"), "variants[0].bake must be a folder name"),
    (lambda r: r["variants"][0].pop("bake"), "variants[0].bake is missing"),
    (lambda r: r["variants"][0].update(scene="/etc/passwd"), "variants[0].scene must be a file"),
    (lambda r: r["variants"][0].update(attempts="x"), "variants[0].attempts must be a list"),
    (lambda r: r["variants"][0].update(attempts=[3]), "variants[0].attempts[0] must be an object"),
    (lambda r: r["variants"][0].update(front="x"), "variants[0].front must be an object"),
    (lambda r: r["variants"][0].update(frames="1:3"), "variants[0].frames must be"),
    (lambda r: r["variants"][0].update(wall_s="1 s"), "variants[0].wall_s must be a number"),
    (lambda r: r.update(comparison="x"), "comparison must be an object"),
    (lambda r: r.update(comparison={"sheet": "../x.png"}), "comparison.sheet must be a file"),
    (lambda r: r.update(engine=[1]), "engine must be an object"),
    (lambda r: r.update(name=5), "name must be a text"),
    (lambda r: r.update(runs=[None]), "runs[0] must be an object"),
])
@pytest.mark.parametrize("command", ["status", "compare", "run"])
def test_a_wedge_json_of_the_wrong_shape_is_one_line_naming_the_field(capsys, tmp_path, scene, change, field,
                                                                      command):
    out = tmp_path / "w"
    our_wedge(scene, out)
    r = json.loads((out / "wedge.json").read_text())
    change(r)
    (out / "wedge.json").write_text(json.dumps(r))
    argv = ("wedge", scene, "--vary", VARY, "--out", out, "--resume") if command == "run" else ("wedge", command, out)
    line = refused(capsys, *argv)
    assert str(out / "wedge.json") in line and field in line, line


@pytest.mark.parametrize("depth", [100, 900, 100_000])
@pytest.mark.parametrize("command", [("status", "--json"), ("compare",)])
def test_a_wedge_json_nested_too_deeply_is_one_line(capsys, tmp_path, scene, command, depth):
    """900 levels are read by json.loads, then overflow the stack of whatever walks them (status --json printing
    them, compare saving wedge.json): refused by the record reader's depth limit (MAX_JSON_DEPTH)."""
    out = tmp_path / "w"
    our_wedge(scene, out)
    text = (out / "wedge.json").read_text()
    at = text.index('"overrides": {') + len('"overrides": {')
    (out / "wedge.json").write_text(text[:at] + '"deep": ' + "[" * depth + "]" * depth + ", " + text[at:])
    line = refused(capsys, "wedge", command[0], out, *command[1:])
    assert str(out / "wedge.json") in line and "deep" in line, line


# --- limits -----------------------------------------------------------------------------------------------------

def test_max_variants_is_bounded_and_2000_variants_are_planned_quickly(capsys, tmp_path, scene):
    out = tmp_path / "w"
    assert "--max-variants" in refused(capsys, "wedge", scene, "--vary", VARY, "--out", out, "--max-variants", 20000)
    values = ",".join(str(i) for i in range(1999)) + ",-1"  # the 2000th variant is bad: all are validated first
    t0 = time.monotonic()
    line = refused(capsys, "wedge", scene, "--vary", f"emitters[0].mixture.Ho={values}", "--max-variants", 2000,
                   "--out", out)
    assert "variant 1999_Ho-1" in line and time.monotonic() - t0 < 30
    assert not out.exists()


def test_workers_are_bounded_by_the_machine(capsys, tmp_path, scene):
    t0 = time.monotonic()
    line = refused(capsys, "wedge", scene, "--vary", VARY, "--out", tmp_path / "w", "--workers", 1024)
    assert "--workers: at most 4 per core" in line and "got 1024" in line
    assert time.monotonic() - t0 < 10 and not (tmp_path / "w").exists()
    from saucepan.wedge import local_workers

    assert local_workers(None, 1) == 1 and local_workers(3, 2) == 2  # no idle worker: at most one per variant


# --- accepted nonsense ------------------------------------------------------------------------------------------

def test_the_same_variant_twice_is_refused(capsys, tmp_path, scene):
    out = tmp_path / "w"
    line = refused(capsys, "wedge", scene, "--vary", "emitters[0].mixture.Ho=50,20,50", "--out", out)
    assert "variant 002 has the name 'Ho50' of variant 000" in line and "give each value once" in line
    line = refused(capsys, "wedge", scene, "--vary", "emitters[0].mixture.Ho=50,50.0", "--out", out)
    assert "variant 001" in line
    for names in (["same", "same"], ["a b", "a-b"]):
        w = tmp_path / "w.json"
        w.write_text(json.dumps({"format": "saucepan.wedge/1", "base": scene.name, "variants": [
            {"name": names[0], "set": {"emitters[0].mixture.Ho": 10}},
            {"name": names[1], "set": {"emitters[0].mixture.Ho": 20}}]}))
        line = refused(capsys, "wedge", w, "--out", out)
        assert "variants[1]" in line and "give each variant a name of its own" in line
    assert not out.exists()
    # distinct values keep distinct names, however close
    v = wedge_from_scene(scene, ["emitters[0].speed=0.0500001,0.0500002"]).variants
    assert v[0].name != v[1].name


@pytest.mark.parametrize("option, value", [("--origin", "1e308,0,0"), ("--origin", "0,0,-1001"),
                                           ("--direction", "1e308,0,0"), ("--direction", "0,0,0")])
def test_an_absurd_origin_or_direction_is_refused(capsys, tmp_path, option, value):
    out = make_wedge(tmp_path, (("000_points", ["particles"]),))
    line = refused(capsys, "wedge", "compare", out, f"{option}={value}")
    assert option in line
    assert not (out / "compare").exists()
