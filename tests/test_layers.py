"""The three layers keep their edges: python/saucepan never needs bpy; C++ outside cpp/bindings has no Python."""

import subprocess
import sys
from pathlib import Path

from tests.helpers import ROOT


def test_saucepan_imports_with_bpy_unavailable():
    code = """
import sys, importlib, pkgutil
class NoBpy:
    def find_spec(self, name, path=None, target=None):
        if name == "bpy" or name.startswith("bpy.") or name in ("bmesh", "mathutils"):
            raise ImportError("bpy is not available here")
sys.meta_path.insert(0, NoBpy())
import saucepan
for m in pkgutil.walk_packages(saucepan.__path__, "saucepan."):
    if m.name != "saucepan.__main__":
        importlib.import_module(m.name)
assert "bpy" not in sys.modules
from saucepan.cli import main
assert main(["blend", "Ho_b=1", "My_b=1", "--json"]) == 0
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


def test_no_python_headers_in_the_core():
    offenders = [p for p in (ROOT / "cpp").rglob("*") if p.suffix in (".h", ".cpp", ".hpp")
                 and "bindings" not in p.parts and ("Python.h" in p.read_text() or "pybind11" in p.read_text())]
    assert offenders == []


def test_openvdb_headers_stay_in_few_translation_units():
    users = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "cpp").rglob("*.cpp") if "<openvdb/" in p.read_text())
    assert users == ["cpp/saucepan/vdb/io.cpp", "cpp/saucepan/vdb/levelset.cpp", "cpp/saucepan/vdb/mesh.cpp",
                     "cpp/saucepan/vdb/points.cpp", "cpp/saucepan/vdb/read.cpp", "cpp/saucepan/vdb/surface.cpp"]
