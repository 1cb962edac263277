"""The add-on's bake job without Blender (addon/job.py imports no bpy): it follows the bake's JSON events, not its log,
and words the bake's messages for the panel; and the add-on catches named errors only."""

import importlib.util
import json
import re
import sys

import pytest

from saucepan.bake import read_manifest

from tests.helpers import ROOT

ADDON = ROOT / "addon"


def load_job():
    spec = importlib.util.spec_from_file_location("saucepan_addon_job", ADDON / "job.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def small_scene(tmp_path, frames):
    d = {"format": "saucepan.scene/1", "name": "job test", "units": "SI",
         "time": {"fps": 50, "frame_start": 1, "frame_end": frames},
         "domain": {"min": [0, 0, 0], "max": [0.02, 0.02, 0.02], "cell_size": 0.002, "walls": {"z-": "sticky"}},
         "solver": {"moduli_scale": 0.1},
         "fills": [{"shape": "sphere", "center": [0.01, 0.01, 0.008], "radius": 0.005, "mixture": {"Ho": 1}}]}
    p = tmp_path / "scene.json"
    p.write_text(json.dumps(d))
    return p


def test_job_follows_the_bakes_events(tmp_path):
    job_mod = load_job()
    out = tmp_path / "cache"
    job = job_mod.BakeJob(sys.executable, str(small_scene(tmp_path, 3)), str(out)).start()
    assert job.wait(120) == 0, job.lines
    assert [e["event"] for e in job.events] == ["start", "frame", "frame", "frame", "finished"]
    assert (job.frame, job.done, job.total, job.progress, job.finished) == (3, 3, 3, 1.0, True)
    m = read_manifest(out)
    assert job.particles == m["frames"]["3"]["particles"] and job.error == ""
    assert job.substeps_per_s == pytest.approx(m["frames"]["3"]["substeps"] / m["frames"]["3"]["sim_s"])
    # the log is still there for the human (and for a crash that sends no event), but no JSON is in it
    assert any(line.startswith("frame 3 (3/3)") for line in job.lines)
    assert not any(line.lstrip().startswith("{") for line in job.lines)


def test_a_refused_bake_reports_in_the_panels_words(tmp_path):
    job_mod = load_job()
    scene, out = str(small_scene(tmp_path, 2)), str(tmp_path / "cache")
    assert job_mod.BakeJob(sys.executable, scene, out).start().wait(120) == 0
    job = job_mod.BakeJob(sys.executable, scene, out).start()  # Bake again over a finished bake
    assert job.wait(120) == 2
    assert [e["event"] for e in job.events] == ["error"]
    assert job.error.startswith(f"Cache folder {out}: already holds frames 1-2")
    assert "press Resume to continue it, or Free Bake and then Bake" in job.error and "--" not in job.error


@pytest.mark.parametrize("cli,ui", [
    ("cancelled; finished frames 1-3 are intact in /x; --resume continues",
     "cancelled; finished frames 1-3 are intact in /x; Resume continues"),
    ("frame 4: /x: cannot write (no space left on the disk); finished frames 1-3 are intact; --resume continues "
     "once it is fixed", "frame 4: /x: cannot write (no space left on the disk); finished frames 1-3 are intact; "
     "Resume continues once it is fixed"),
    ("--out /x: holds the bake of another scene ('a', /a.json); pass --overwrite to replace it or bake into another "
     "folder", "Cache folder /x: holds the bake of another scene ('a', /a.json); Free Bake to replace it, or choose "
     "another Cache folder"),
    ("--out /x: holds 1 file(s) named like a bake's (surface_0001.vdb) that no bake.json lists; saucepan never "
     "deletes or replaces files it did not write, so bake into another folder or move them away",
     "Cache folder /x: holds 1 file(s) named like a bake's (surface_0001.vdb) that no bake.json lists; saucepan "
     "never deletes or replaces files it did not write, so choose another Cache folder or move them away"),
    ("/x/bake.json: not a saucepan.bake/1 manifest; saucepan deletes and replaces only the files a bake.json lists, "
     "so bake into another folder",
     "/x/bake.json: not a saucepan.bake/1 manifest; saucepan deletes and replaces only the files a bake.json lists, "
     "so choose another Cache folder"),
    ("the simulation became unstable: ...; try a smaller cell size (domain.cell_size), lower stiffness "
     "(solver.moduli_scale) or a smaller time step (solver.cfl)",
     "the simulation became unstable: ...; try a smaller cell size (the domain's Cell Size), lower stiffness "
     "(the domain's Moduli Scale) or a smaller time step (solver.cfl)"),
])
def test_bake_messages_become_panel_words(cli, ui):
    assert load_job().ui_message(cli) == ui


def test_bake_messages_that_name_flags_are_all_translated():
    """Every message of the bake (saucepan.bake, and saucepan.cache, which checks its folder) that names --resume or
    --overwrite comes out without a flag."""
    job_mod = load_job()
    pkg = ROOT / "python" / "saucepan"
    src = "\n".join(p.read_text(encoding="utf-8") for d in ("bake", "cache") for p in sorted((pkg / d).glob("*.py")))
    pieces = re.findall(r'f?"([^"\n]*--(?:resume|overwrite)[^"\n]*)"', src)
    assert len(pieces) >= 4
    for p in pieces:
        assert "--resume" not in job_mod.ui_message(p) and "--overwrite" not in job_mod.ui_message(p), p


def test_the_addon_catches_named_errors_only():
    """No bare 'except:' or 'except Exception': the add-on catches saucepan's own errors and OSError, and reports
    them; anything else is a bug and keeps its traceback."""
    offenders = []
    for p in sorted(ADDON.glob("*.py")):
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
            if re.search(r"except\s*(:|Exception\b|BaseException\b)", line):
                offenders.append(f"{p.name}:{n}: {line.strip()}")
    assert offenders == []


def test_the_constituent_limit_is_the_solvers():
    ops = (ADDON / "ops.py").read_text(encoding="utf-8")
    assert "MAX_CONSTITUENTS" in ops and not re.search(r">=\s*8\b", ops)


def test_progress_reads_as_an_artist_reads_it(tmp_path):
    job_mod = load_job()
    assert [job_mod.duration_text(s) for s in (None, float("nan"), 0.4, 45, 200, 3600 + 5 * 60 + 9)] == \
        ["-", "-", "0 s", "45 s", "3 min 20 s", "1 h 05 min"]
    job = job_mod.BakeJob(sys.executable, "scene.json", str(tmp_path / "cache"))
    assert job_mod.progress_lines(job) == ["Frame - (0/0)", "ETA -"]  # before the first event
    out = tmp_path / "cache"
    job = job_mod.BakeJob(sys.executable, str(small_scene(tmp_path, 3)), str(out)).start()
    assert job.wait(120) == 0, job.lines
    m = read_manifest(out)["frames"]["3"]
    # after the last frame: the count, nothing left, the bake's rate and particles, each line short for the panel
    assert job_mod.progress_lines(job) == ["Frame 3 (3/3)", "ETA 0 s", f"{m['substeps'] / m['sim_s']:,.0f} substeps/s",
                                           f"{m['particles']:,} particles"]
