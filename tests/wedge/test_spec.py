"""The wedge spec (saucepan.wedge): --vary lists multiply or pair up, field paths set what they name, every variant
is validated as a scene before anything is written, and a bad spec is one line naming the field, exit status 2 and
nothing baked. The shipped wedges (presets/wedges/) are the paper's series: each variant is the shipped scene."""

import json
import sys
from pathlib import Path

import pytest

from saucepan.scene import load_scene
from saucepan.wedge import load_wedge, parse_path, set_path, split_values, wedge_from_scene

from tests.helpers import ROOT, run_cli, tiny_nozzle_scene, write_scene
from tests.helpers import refused_in_process as wedge_error

WEDGES = ROOT / "presets" / "wedges"
SCENES = ROOT / "presets" / "scenes"


@pytest.fixture
def scene(tmp_path):
    return write_scene(tmp_path, tiny_nozzle_scene(), "tiny.json")


# --- bad specs: one line naming the field, status 2, nothing baked --------------------------------------------

@pytest.mark.parametrize("vary, field, why", [
    (["solver.cfll=0.4"], "solver.cfll", "unknown field"),                        # an unknown path
    (["emitters[0].mixtur.Ho=1"], "emitters[0].mixtur", "unknown field"),
    (["emitters[3].speed=1"], "emitters[3]", "no such item"),
    (["emitters[0].mixture.Xq=1"], "emitters[0].mixture.Xq", "neither a scene material nor a preset"),
    (["blending="], "--vary blending", "value list is empty"),                     # an empty value list
    (["emitters[0].speed=0.05,,0.1"], "--vary emitters[0].speed", "value 2 of 3 is empty"),
    (["domain.cell_size=0.002,0"], "domain.cell_size", "must be >= 0.0001 [m], got 0"),   # out of the domain
    (["emitters[0].mixture.Ho=50,-1"], "emitters[0].mixture.Ho", "weight must be >= 0, got -1"),
    (["blending=nonlinear,fudge"], "blending", "unknown model"),
    (["domain.cell_size=0.0015"], "domain.cell_size", "whole number of cells"),
    (["time.fps=0"], "time.fps", "must be > 0 [1/s]"),
])
def test_a_bad_vary_is_one_line_naming_the_field_and_nothing_is_baked(capsys, tmp_path, scene, vary, field, why):
    out = tmp_path / "w"
    line = wedge_error(capsys, "wedge", scene, *[a for v in vary for a in ("--vary", v)], "--out", out)
    assert field in line and why in line, line
    assert not out.exists()


def test_zip_with_lists_of_different_lengths_is_refused(capsys, tmp_path, scene):
    out = tmp_path / "w"
    line = wedge_error(capsys, "wedge", scene, "--vary", "emitters[0].mixture.Ho=0,50", "--vary",
                       "emitters[0].mixture.My=100,50,0", "--zip", "--out", out)
    assert "emitters[0].mixture.My: 3 values, but emitters[0].mixture.Ho has 2" in line
    assert not out.exists()


def test_more_than_1000_variants_need_max_variants(capsys, tmp_path, scene):
    out = tmp_path / "w"
    seeds = "solver.seed=" + ",".join(str(i) for i in range(11))
    speeds = "emitters[0].speed=" + ",".join(f"{0.01 * i:.2f}" for i in range(1, 11))
    cfl = "solver.cfl=" + ",".join(f"{0.05 * i:.2f}" for i in range(1, 11))
    line = wedge_error(capsys, "wedge", scene, "--vary", seeds, "--vary", speeds, "--vary", cfl, "--out", out)
    assert "11 x 10 x 10 = 1100 variants, more than 1000; pass --max-variants 1100" in line
    # --max-variants lifts the bound: the spec is then validated in full (cfl 1.5 is outside (0, 1])
    line = wedge_error(capsys, "wedge", scene, "--vary", seeds, "--vary", speeds, "--vary", cfl + ",1.5",
                       "--max-variants", "1210", "--out", out)
    assert "solver.cfl: must be" in line and "1.5" in line
    line = wedge_error(capsys, "wedge", scene, "--vary", "emitters[0].speed=0.01,0.02,0.03", "--max-variants", "2",
                       "--out", out)
    assert "3 variants, more than 2" in line
    assert not out.exists()


def test_the_command_line_exits_2_with_one_line(tmp_path, scene):
    r = run_cli("wedge", scene, "--vary", "domain.cell_size=0", "--out", tmp_path / "w")
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "domain.cell_size" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "w").exists()


def write_wedge(tmp_path, d, name="w.json"):
    p = tmp_path / name
    p.write_text(json.dumps(d))
    return p


@pytest.mark.parametrize("spec, field", [
    ({"vary": [{"path": "blending", "values": []}]}, "vary[0].values"),
    ({"vary": [{"path": "blending", "values": ["linear"]}], "varry": 1}, "varry: unknown field"),
    ({"variants": [{"set": {"blending": "linear"}}, {"set": {"domain.cell_size": -1}}]}, "domain.cell_size"),
    ({"variants": [{"set": {"solver.cfll": 1}}]}, "solver.cfll: unknown field"),
    ({"vary": [{"path": "emitters[0].mixture.Ho", "values": [0, 50]},
               {"path": "emitters[0].mixture.My", "values": [1]}], "zip": True}, "emitters[0].mixture.My: 1 value"),
    ({}, "vary, variants: give one of them"),
    ({"vary": [{"path": "blending", "values": ["linear"]}], "frames": [3, 1]}, "frames"),
    ({"format": "saucepan.wedge/2", "vary": [{"path": "blending", "values": ["linear"]}]}, "format"),
])
def test_a_bad_wedge_file_is_one_line_naming_the_field(capsys, tmp_path, scene, spec, field):
    d = {"format": "saucepan.wedge/1", "base": scene.name} | spec
    w = write_wedge(tmp_path, d)
    out = tmp_path / "w"
    line = wedge_error(capsys, "wedge", w, "--out", out)
    assert field in line and str(w) in line, line
    assert not out.exists()


def test_options_of_another_mode_are_refused(capsys, tmp_path, scene):
    assert "--vary and --zip go with a scene file" in wedge_error(
        capsys, "wedge", WEDGES / "fig1_honey_mayo.preview.json", "--vary", "blending=linear", "--out", tmp_path)
    assert "--workers: starts workers of the local cluster only" in wedge_error(
        capsys, "wedge", scene, "--vary", "blending=linear", "--out", tmp_path / "w", "--scheduler",
        "tcp://127.0.0.1:1", "--workers", "2")
    assert "--scheduler: must be local or" in wedge_error(
        capsys, "wedge", scene, "--vary", "blending=linear", "--out", tmp_path / "w", "--scheduler", "127.0.0.1")
    assert "--out DIR is required" in wedge_error(capsys, "wedge", scene, "--vary", "blending=linear")
    assert "wedge status: --vary does not apply" in wedge_error(capsys, "wedge", "status", tmp_path, "--vary", "a=1")
    assert "not a wedge folder" in wedge_error(capsys, "wedge", "status", tmp_path)
    assert "--threads-per-bake: must be a whole number" in wedge_error(
        capsys, "wedge", scene, "--vary", "blending=linear", "--out", tmp_path / "w", "--threads-per-bake", "0")


# --- what a spec makes ----------------------------------------------------------------------------------------

def test_vary_lists_multiply_and_zip_pairs_them(scene):
    w = wedge_from_scene(scene, ["emitters[0].mixture.Ho=0,50", "blending=nonlinear,linear,labels"])
    assert [v.name for v in w.variants] == [
        "000_Ho0_nonlinear", "001_Ho0_linear", "002_Ho0_labels", "003_Ho50_nonlinear", "004_Ho50_linear",
        "005_Ho50_labels"]
    v = w.variants[4]
    assert v.overrides == {"emitters[0].mixture.Ho": 50, "blending": "linear"}
    assert v.raw["emitters"][0]["mixture"] == {"Ho": 50, "My": 50} and v.raw["blending"] == "linear"
    assert v.raw["domain"] == tiny_nozzle_scene()["domain"]  # the rest is the base scene's
    assert len({x.digest for x in w.variants}) == 6
    z = wedge_from_scene(scene, ["emitters[0].mixture.Ho=0,50,100", "emitters[0].mixture.My=100,50,0"], zipped=True)
    assert [(v.raw["emitters"][0]["mixture"]["Ho"], v.raw["emitters"][0]["mixture"]["My"]) for v in z.variants] == \
        [(0, 100), (50, 50), (100, 0)]
    assert z.mode == "zip" and w.mode == "cartesian"


def test_values_are_json_or_words_and_paths_make_missing_sections(scene):
    assert split_values('[0,0,-9.81],[0,0,-4.9],"a,b",{"x":[1,2]}') == ['[0,0,-9.81]', '[0,0,-4.9]', '"a,b"',
                                                                       '{"x":[1,2]}']
    w = wedge_from_scene(scene, ["domain.gravity=[0,0,-9.81],[0,0,-4.9]", "surfacing.voxel_size=0.0005"])
    assert [v.raw["domain"]["gravity"] for v in w.variants] == [[0, 0, -9.81], [0, 0, -4.9]]
    assert all(v.raw["surfacing"] == {"voxel_size": 0.0005} for v in w.variants)  # the base has no surfacing
    assert parse_path("emitters[0].mixture.Ho_b", "x") == ["emitters", 0, "mixture", "Ho_b"]
    raw = {"colliders": [{"motion": {"positions": [[0, 0, 0], [1, 1, 1]]}}]}
    set_path(raw, parse_path("colliders[0].motion.positions[1]", "x"), [2, 2, 2])
    assert raw["colliders"][0]["motion"]["positions"] == [[0, 0, 0], [2, 2, 2]]


def test_mesh_files_stay_found_from_the_variants_folder():
    w = wedge_from_scene(SCENES / "cup_mayo_honey.preview.json", ["blending=nonlinear,linear"])
    files = [c["file"] for c in w.variants[0].raw["colliders"]]
    assert files and all(Path(f).is_absolute() and Path(f).is_file() for f in files)
    assert Path(files[0]).parent == (SCENES / "meshes").resolve()


# --- the shipped wedges ---------------------------------------------------------------------------------------

def test_shipped_wedges_are_what_make_wedges_writes(tmp_path):
    sys.path.insert(0, str(WEDGES))
    try:
        import make_wedges
    finally:
        sys.path.remove(str(WEDGES))
    written = make_wedges.write_all(tmp_path)
    assert sorted(p.name for p in written) == sorted(p.name for p in WEDGES.glob("*.json"))
    for p in written:
        assert p.read_text() == (WEDGES / p.name).read_text(), p.name


@pytest.mark.parametrize("res", ["preview", "paper"])
def test_shipped_wedges_are_the_papers_series_of_the_shipped_scenes(res):
    shipped_count = 0
    for name, mixes in (("fig1_honey_mayo", ("honey", "mayo")), ("fig9_cutlet_mayo", ("cutlet", "mayo")),
                        ("fig10_honey_oyster", ("honey", "oyster"))):
        w = load_wedge(WEDGES / f"{name}.{res}.json")
        a, b = mixes
        assert [v.name[4:] for v in w.variants] == [f"{a}{p}_{b}{100 - p}" for p in (0, 25, 50, 75, 100)] + \
            [f"{a}50_{b}50_linear", f"{a}50_{b}50_labels"]
        for v in w.variants:  # the variant bakes exactly what the shipped scene bakes
            assert v.digest == load_scene(SCENES / f"nozzle_{v.name[4:]}.{res}.json").digest(), v.name
            shipped_count += 1
    tri = load_wedge(WEDGES / f"fig11_mustard_mayo_honey.{res}.json")
    weights = [tuple(v.raw["emitters"][0]["mixture"][k] for k in ("Ms", "My", "Ho")) for v in tri.variants]
    assert weights == [(100, 0, 0), (0, 100, 0), (0, 0, 100), (50, 50, 0), (50, 0, 50), (0, 50, 50), (33, 33, 33)]
    for v in tri.variants:
        s = SCENES / f"nozzle_{v.name[4:]}.{res}.json"
        if s.exists():
            assert v.digest == load_scene(s).digest(), v.name
            shipped_count += 1
    assert shipped_count == 21 + 4
    cell = 0.001 if res == "preview" else 0.0005
    assert {v.raw["domain"]["cell_size"] for v in tri.variants} == {cell}
