"""Records read against their shape (issue 31): bake.json nested too deeply or with a field of the wrong type is one
InputError naming the file and the field, never a KeyError, TypeError or RecursionError in a reader; a checkpoint
whose header has the wrong shape is skipped like a damaged one."""

import json

import pytest

from saucepan.cache import MANIFEST, read_manifest
from saucepan.cache.checkpoint import MAGIC, checkpoint_path, read_checkpoint, write_checkpoint
from saucepan.cache.folder import read_record
from saucepan.errors import InputError
from saucepan.schema import MAX_JSON_DEPTH

#: The fields of bake.json that saucepan bake writes, as a reader meets them.
GOOD = {"format": "saucepan.bake/1", "saucepan_version": "0.1.0", "openvdb_version": "10.0.1",
        "scene": {"path": "/x/scene.json", "name": "s", "sha256": "ab"},
        "settings": {"fps": 50, "frame_start": 1, "frame_end": 2, "threads": 2, "cell_size": 0.002,
                     "domain": {"min": [0, 0, 0], "max": [0.02, 0.02, 0.02]}, "blending": "nonlinear",
                     "checkpoint_every": 3, "surfacing": {"voxel_size": 0.0005, "smoothing_radius": 0.0012,
                                                          "half_width": 3.0, "keep_volume": True,
                                                          "particle_spacing": 0.001},
                     "outputs": ["surface", "particles"], "mesh": {"isovalue": 0.0, "adaptivity": 0.01}},
        "materials": [{"label": "Ho", "name": "honey", "color": "#b5651d", "h": 1.0, "eta": 1.0, "sigma_y": 0.0,
                       "density": 1400.0}],
        "files": {}, "status": "done", "completed": [1, 2], "checkpoints": [], "writing": None,
        "frames": {"1": {"frame": 1, "time": 0.0, "substeps": 0, "threads": 0, "particles": 10, "sim_s": 0.0,
                         "surfacing_s": 0.1, "write_s": 0.0, "wall_s": 0.1, "state_sha256": "cd", "mesh_s": 0.0}}}


def write(folder, m):
    folder.mkdir(exist_ok=True)
    (folder / MANIFEST).write_text(json.dumps(m))
    return folder


def test_a_good_bake_json_reads(tmp_path):
    assert read_manifest(write(tmp_path / "b", GOOD)) == GOOD
    assert read_manifest(write(tmp_path / "c", {"format": "saucepan.bake/1"})) == {"format": "saucepan.bake/1"}


def test_a_frame_record_reads_with_and_without_its_time_step_bounds(tmp_path):
    """dt_bounds, the substeps each time-step bound set, came with issue 32: a bake.json before it (GOOD) reads, and
    so does one with it."""
    m = json.loads(json.dumps(GOOD))
    m["frames"]["2"] = m["frames"]["1"] | {"frame": 2, "substeps": 101, "dt_bounds": {"cfl": 98, "capillary": 3}}
    m["frames"]["1"]["dt_bounds"] = {}
    assert read_manifest(write(tmp_path / "b", m)) == m


@pytest.mark.parametrize("field, value, must_be", [
    ("settings", "x", "an object"),  # measure front: a TypeError (exit 70)
    ("settings.fps", "50", "a number > 0"), ("settings.fps", 0, "a number > 0"),
    ("settings.frame_start", 1.5, "a whole number"), ("settings.surfacing", [], "an object"),
    ("settings.surfacing.particle_spacing", None, "a number > 0"), ("settings.outputs", "surface", "a list of strings"),
    ("settings.domain.min", [0, 0], "a list of 3 numbers"), ("scene", [], "an object"), ("scene.path", 3, "a string"),
    ("completed", ["1"], "a list of whole numbers"), ("completed", {"1": 1}, "a list of whole numbers"),
    ("checkpoints", [True], "a list of whole numbers"), ("frames", [], "an object"), ("writing", "2", "a whole number"),
    ("materials", {"Ho": 1}, "a list"), ("materials[0]", "Ho", "an object"), ("materials[0].label", 1, "a string"),
    ("frames.1", 3, "an object"), ("frames.1.time", "0", "a finite number"), ("frames.x", {}, "keyed by frame"),
    ("frames.1.dt_bounds", [3], "an object of whole numbers >= 0"),
    ("frames.1.dt_bounds", {"cfl": 1.5}, "an object of whole numbers >= 0"),
    ("frames.1.dt_bounds", {"cfl": -1}, "an object of whole numbers >= 0"),
])
def test_a_field_of_the_wrong_type_is_one_line_naming_the_file_and_the_field(tmp_path, field, value, must_be):
    m = json.loads(json.dumps(GOOD))
    if field == "frames.x":
        m["frames"] = {"x": {}}
    elif field.startswith("materials[0]"):
        if "." in field:
            m["materials"][0]["label"] = value
        else:
            m["materials"][0] = value
    else:
        *parents, last = field.split(".")
        node = m
        for p in parents:
            node = node[p]
        node[last] = value
    folder = write(tmp_path / "b", m)
    with pytest.raises(InputError) as e:
        read_manifest(folder)
    assert str(e.value).startswith(f"{folder / MANIFEST}: {field}: must be {must_be}"), str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("depth", [MAX_JSON_DEPTH + 1, 900, 5000])
def test_a_record_nested_too_deeply_is_refused_before_it_is_parsed(tmp_path, depth):
    """900 levels parsed, and a reader recursing over them later raised RecursionError; 5000 did in json.loads."""
    p = tmp_path / MANIFEST
    p.write_text('{"format": "saucepan.bake/1", "frames": {"1": ' + "[" * (depth - 2) + "]" * (depth - 2) + "}}")
    with pytest.raises(InputError) as e:
        read_record(p, "saucepan.bake/1", "bake manifest", "bake into another folder")
    assert str(e.value) == (f"{p}: not a readable bake manifest (its JSON is nested too deeply: {depth} levels of "
                            f"lists and objects, at most {MAX_JSON_DEPTH}); bake into another folder")


@pytest.mark.parametrize("header", [
    b"[1, 2]", b'{"frame": "1", "scene_sha256": "d", "bytes": 5, "state_sha256": "s"}',
    b'{"frame": 1, "scene_sha256": "d", "bytes": "5", "state_sha256": "s"}',
    b'{"frame": 1, "scene_sha256": ["d"], "bytes": 5, "state_sha256": {}}',
    b'{"frame": 1, "scene_sha256": "d", "bytes": [[[]]], "state_sha256": "s"}',
    b"[" * 5000 + b"]" * 5000, b"[" * 990 + b"]" * 990, b"\xff\xfe{}", b"null", b'"text"',
])
def test_a_checkpoint_header_of_the_wrong_shape_is_skipped(tmp_path, header):
    (tmp_path / "checkpoints").mkdir()
    checkpoint_path(tmp_path, 1).write_bytes(MAGIC + header + b"\nstate")
    assert read_checkpoint(tmp_path, 1, "d") is None


def test_a_good_checkpoint_reads_back(tmp_path):
    assert write_checkpoint(tmp_path, 3, "d", b"state", []) == [3]
    assert read_checkpoint(tmp_path, 3, "d") == b"state"
    assert read_checkpoint(tmp_path, 3, "other scene") is None
