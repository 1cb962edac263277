"""The limits of issue 31 in the schema: JSON nested deeper than MAX_JSON_DEPTH is refused before it is parsed, the
counts of fills, emitters and colliders are checked before any item is read, material labels follow the preset
rule, and mesh files' indices and coordinates are checked naming the file and the value."""

import json
import struct

import numpy as np
import pytest

from saucepan import schema
from saucepan.errors import InputError
from saucepan.meshio import read_mesh, read_obj
from saucepan.schema import MAX_JSON_DEPTH, check_counts, is_label, json_depth, read_json_file


@pytest.mark.parametrize("text, depth", [
    ("1", 0), ('"[[[["', 0), ("[]", 1), ("[[], [[]]]", 3), ('{"a": [1, {"b": "[[[[{{{{"}]}', 3),
    ('["\\"[[[", []]', 2), ('["\\\\", [[]]]', 3), ("[" + ", ".join(["[]"] * 50) + "]", 2), ("[" * 100 + "]" * 100, 100),
    ('{"k\\u005b": {"v": "]]]]"}}', 2),
])
def test_json_depth_counts_brackets_outside_strings(text, depth):
    assert json_depth(text) == depth
    assert json_depth(text) == _depth(json.loads(text))


def _depth(v):
    if isinstance(v, dict):
        return 1 + max(map(_depth, v.values()), default=0)
    if isinstance(v, list):
        return 1 + max(map(_depth, v), default=0)
    return 0


@pytest.mark.parametrize("depth", [MAX_JSON_DEPTH + 1, 500, 990])  # 990: json.loads itself still parses it
def test_a_json_file_nested_too_deeply_is_refused_before_it_is_parsed(tmp_path, depth):
    p = tmp_path / "deep.json"
    p.write_text('{"format": "saucepan.scene/1", "x": ' + "[" * (depth - 1) + "]" * (depth - 1) + "}")
    with pytest.raises(InputError) as e:
        read_json_file(p, "scene file")
    assert str(e.value) == (f"{p}: not a scene file: its JSON is nested too deeply ({depth} levels of lists and "
                            f"objects; at most {MAX_JSON_DEPTH})")


def test_json_as_deep_as_the_limit_is_read(tmp_path):
    p = tmp_path / "ok.json"
    p.write_text("[" * MAX_JSON_DEPTH + "]" * MAX_JSON_DEPTH)
    assert _depth(read_json_file(p, "scene file")) == MAX_JSON_DEPTH


@pytest.mark.parametrize("name, limit", [("fills", schema.MAX_FILLS), ("emitters", schema.MAX_EMITTERS),
                                         ("colliders", schema.MAX_COLLIDERS)])
def test_counts_are_checked_before_any_item(name, limit):
    check_counts({name: [None] * limit})  # the items are not looked at
    with pytest.raises(InputError, match=rf"^{name}: at most {limit} {name} in a scene, got {limit + 1:,}$"):
        check_counts({name: [None] * (limit + 1)})


def test_labels_follow_the_preset_rule_and_are_short():
    assert is_label("Ho_b") and is_label("A" * schema.MAX_LABEL_LENGTH)
    for bad in ("A" * (schema.MAX_LABEL_LENGTH + 1), "2x", "a b", "x'); import os", "mix\n", "", None, 3):
        assert not is_label(bad), bad


CUBE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
FACES = ("f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\n"
         "f 4 5 8\n")


@pytest.mark.parametrize("text, message", [
    (CUBE + FACES.replace("f 1 3 2", "f 9 3 2"), "cube.obj:9: face index 9 out of range: the file has 8 vertices, "
                                                 "numbered 1 to 8"),
    (CUBE + FACES.replace("f 1 3 2", "f 100000000000000000000 3 2"),  # an OverflowError in numpy
     "cube.obj:9: face index 100000000000000000000 out of range: the file has 8 vertices"),
    (CUBE + FACES.replace("f 1 3 2", "f -9 3 2"), "cube.obj:9: face index -9 out of range"),
    (CUBE + FACES.replace("f 1 3 2", "f 0 3 2"), "cube.obj:9: face index 0 out of range"),
    (CUBE.replace("v 1 1 1", "v nan 1 1") + FACES, "cube.obj:7: a vertex must be 'v x y z' with 3 finite numbers, "
                                                   "got 'v nan 1 1'"),
    (CUBE.replace("v 1 1 1", "v 1e400 1 1") + FACES, "cube.obj:7: a vertex must be 'v x y z' with 3 finite"),
])
def test_an_obj_files_bad_index_or_coordinate_names_the_file_line_and_value(tmp_path, text, message):
    p = tmp_path / "cube.obj"
    p.write_text(text)
    with pytest.raises(InputError) as e:
        read_obj(p)
    assert str(e.value).startswith(str(tmp_path) + "/") and message in str(e.value), str(e.value)


def _ply(path, vertices, faces):
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices)}\nproperty float x\n"
            f"property float y\nproperty float z\nelement face {len(faces)}\nproperty list uchar int vertex_indices\n"
            "end_header\n").encode()
    body = b"".join(struct.pack("<3f", *v) for v in vertices) + b"".join(struct.pack("<B3i", 3, *f) for f in faces)
    path.write_bytes(head + body)


@pytest.mark.parametrize("change, message", [
    (lambda v, f: f.__setitem__(3, [0, 1, 8]), "triangle 3 has vertex index 8, out of range: the file has 8 "
                                               "vertices, indices 0 to 7"),
    (lambda v, f: f.__setitem__(0, [0, -1, 2]), "triangle 0 has vertex index -1, out of range"),
    (lambda v, f: v.__setitem__(6, [float("nan"), 1, 1]), "vertex 6 is (nan, 1, 1): every coordinate must be a "
                                                          "finite number (1 vertices are not)"),
])
def test_a_ply_files_bad_index_or_coordinate_names_the_file_and_value(tmp_path, change, message):
    obj = tmp_path / "cube.obj"
    obj.write_text(CUBE + FACES)
    v, t = read_obj(obj)
    v, t = v.tolist(), t.tolist()
    change(v, t)
    p = tmp_path / "cube.ply"
    _ply(p, v, t)
    with pytest.raises(InputError) as e:
        read_mesh(p)
    assert str(e.value).startswith(f"{p}: {message}"), str(e.value)


def test_a_good_mesh_file_reads_as_before(tmp_path):
    obj = tmp_path / "cube.obj"
    obj.write_text(CUBE + FACES)
    v, t = read_mesh(obj)
    assert v.shape == (8, 3) and t.shape == (12, 3) and t.min() == 0 and t.max() == 7
    p = tmp_path / "cube.ply"
    _ply(p, v.tolist(), t.tolist())
    v2, t2 = read_mesh(p)
    assert np.array_equal(v2, v) and np.array_equal(t2, t)
