"""The comparison's front figure: on synthetic frames whose front is known (a lattice of particles on a 45 degree
plate, reaching 2, 3, 4, 5 mm downhill from under the nozzle), the front along the plate's downhill direction from
the points files is that distance, the one from the surface files within half a particle spacing of it (the level
set of a lattice three particles thick bulges a little past its edge), and both go into wedge.json and the plot."""

import json

import numpy as np
import pytest

from saucepan import _core
from saucepan.bake import frame_path
from saucepan.measure import front_of_points, measure_front
from saucepan.scene import load_scene
from saucepan.wedge import compare

CELL = 0.001           # [m]
SPACING = CELL / 2     # particle spacing [m]
POINT = np.array([0.01, 0.01, 0.01])          # on the plate, under the nozzle [m]
NORMAL = np.array([1.0, 0.0, 1.0]) / np.sqrt(2)
DOWNHILL = np.array([1.0, 0.0, -1.0]) / np.sqrt(2)
FRONTS = {1: 0.002, 2: 0.003, 3: 0.004, 4: 0.005}  # [m] per frame


def scene():
    return {"format": "saucepan.scene/1", "name": "synthetic plate", "time": {"fps": 50.0, "frame_start": 1,
                                                                           "frame_end": 4},
            "domain": {"min": [0, 0, 0], "max": [0.03, 0.02, 0.03], "cell_size": CELL},
            "emitters": [{"center": [0.01, 0.01, 0.02], "radius": 0.002, "speed": 0.02, "mixture": {"Ho": 1}}],
            "colliders": [{"shape": "plane", "point": POINT.tolist(), "normal": NORMAL.tolist(),
                           "boundary": "sticky"}]}


def lattice(length):
    """Particles of spacing SPACING filling 0 < u < @a length downhill, |w| < 2 mm across, 0 < n < 1.5 mm above
    the plate (u, w, n from POINT along DOWNHILL, y and NORMAL) [m]."""
    u = (np.arange(round(length / SPACING)) + 0.5) * SPACING
    w = (np.arange(8) - 3.5) * SPACING
    n = (np.arange(3) + 0.5) * SPACING
    U, W, N = (a.ravel() for a in np.meshgrid(u, w, n, indexing="ij"))
    return POINT + U[:, None] * DOWNHILL + W[:, None] * np.array([0.0, 1.0, 0.0]) + N[:, None] * NORMAL


def write_bake(folder, scene_path, outputs):
    """A bake folder of FRONTS's frames, written with the core's writers, and its bake.json."""
    folder.mkdir()
    frames = {}
    for f, length in FRONTS.items():
        x = lattice(length)
        v, mix = np.zeros_like(x), np.ones((len(x), 1), np.float32)
        if "surface" in outputs:
            _core.write_surface(str(frame_path(folder, "surface", f)), x, v, mix, ["Ho"], SPACING / 2, SPACING,
                                1.2 * SPACING)
        if "particles" in outputs:
            _core.write_points(str(frame_path(folder, "particles", f)), x, v, mix,
                               np.arange(len(x), dtype=np.int64), ["Ho"], CELL)
        frames[str(f)] = {"time": (f - 1) / 50.0, "particles": len(x)}
    manifest = {"format": "saucepan.bake/1", "status": "done", "completed": sorted(FRONTS), "frames": frames,
                "scene": {"path": str(scene_path), "name": "synthetic plate",
                          "sha256": load_scene(scene_path).digest()},
                "settings": {"fps": 50.0, "frame_start": 1, "frame_end": 4, "cell_size": CELL, "outputs": outputs,
                             "surfacing": {"particle_spacing": SPACING},
                             "domain": {"min": [0, 0, 0], "max": [0.03, 0.02, 0.03]}},
                "materials": [{"label": "Ho", "name": "honey", "color": "#b5651d"}], "checkpoints": []}
    (folder / "bake.json").write_text(json.dumps(manifest))


def test_front_of_a_points_file_is_the_lattice_edge(tmp_path):
    x = lattice(0.004)
    p = tmp_path / "particles_0001.vdb"
    _core.write_points(str(p), x, np.zeros_like(x), np.ones((len(x), 1), np.float32),
                       np.arange(len(x), dtype=np.int64), ["Ho"], CELL)
    assert front_of_points(p, DOWNHILL, POINT, SPACING) == pytest.approx(0.004, abs=1e-6)
    # across the plate the lattice reaches 2 mm to either side (8 spacings wide)
    assert front_of_points(p, [0, 1, 0], POINT, SPACING) == pytest.approx(0.002, abs=1e-6)


def make_wedge(tmp_path, kinds):
    out = tmp_path / "w"
    (out / "variants").mkdir(parents=True)
    variants = []
    for name, outputs in kinds:
        sp = out / "variants" / f"{name}.json"
        sp.write_text(json.dumps(scene()))
        write_bake(out / name, sp.resolve(), outputs)
        variants.append({"index": len(variants), "name": name, "bake": name, "scene": f"variants/{name}.json",
                         "status": "done", "overrides": {}, "attempts": []})
    (out / "wedge.json").write_text(json.dumps({"format": "saucepan.wedge-result/1", "name": "synthetic",
                                                "variants": variants}))
    return out


@pytest.fixture
def synthetic_wedge(tmp_path):
    return make_wedge(tmp_path, (("000_points", ["particles"]), ("001_surface", ["surface", "particles"])))


def test_without_points_files_the_fronts_are_drawn_and_the_sheet_is_not(tmp_path):
    out = make_wedge(tmp_path, (("000_surface_only", ["surface"]),))
    said = []
    comp = compare(out, log=said.append)
    assert comp["sheet"] is None and not (out / "compare" / "contact_sheet.png").exists()
    assert any("contact sheet: not drawn" in s for s in said)
    front = json.loads((out / "wedge.json").read_text())["variants"][0]["front"]
    assert front["source"] == "surface"
    assert [p["front_m"] for p in front["frames"]] == pytest.approx(list(FRONTS.values()), abs=0.5 * SPACING)


def test_compare_measures_the_known_front_along_the_plate(synthetic_wedge):
    out = synthetic_wedge
    comp = compare(out)
    assert comp["frames"] == [1, 2, 3, 4] and comp["variants"] == ["000_points", "001_surface"]
    r = json.loads((out / "wedge.json").read_text())
    points, surface = (v["front"] for v in r["variants"])
    assert points["source"] == "points" and surface["source"] == "surface"
    for f in (points, surface):  # the default axis: downhill on the plate, from under the nozzle
        assert f["axis"]["direction"] == pytest.approx(DOWNHILL.tolist(), abs=1e-9)
        assert f["axis"]["origin_m"] == pytest.approx(POINT.tolist(), abs=1e-9)
        assert [p["frame"] for p in f["frames"]] == [1, 2, 3, 4]
        assert [p["time_s"] for p in f["frames"]] == pytest.approx([0, 0.02, 0.04, 0.06])
    assert [p["front_m"] for p in points["frames"]] == pytest.approx(list(FRONTS.values()), abs=1e-6)
    assert [p["front_m"] for p in surface["frames"]] == pytest.approx(list(FRONTS.values()), abs=0.5 * SPACING)
    assert points["last_m"] == pytest.approx(0.005, abs=1e-6)
    from PIL import Image

    for png in (comp["front_plot"], comp["sheet"]):
        with Image.open(out / png) as im:
            assert im.size[0] >= 600


def test_compare_with_a_given_direction_and_frames(synthetic_wedge):
    out = synthetic_wedge
    up = -DOWNHILL  # uphill from under the nozzle the lattice starts at the nozzle: its far end is half a spacing
    comp = compare(out, frames=[2, 4], direction=up, origin=POINT)
    assert comp["frames"] == [2, 4]
    r = json.loads((out / "wedge.json").read_text())
    points = r["variants"][0]["front"]
    assert [p["front_m"] for p in points["frames"]] == pytest.approx([0.0] * 4, abs=1e-6)
    axis, rows = measure_front(out / "000_points", DOWNHILL, POINT, source="points")
    assert [fr for _, _, fr in rows] == pytest.approx(list(FRONTS.values()), abs=1e-6)
