"""Out of memory inside a parallel loop is an error, not an abort.

An exception that leaves an OpenMP loop's body calls std::terminate: the process dies of SIGABRT with "terminate
called after throwing an instance of 'std::bad_alloc'" instead of Python's MemoryError, which the bake turns into a
message and a kept checkpoint. Each case runs in a child process whose address space is capped (RLIMIT_AS) a few
MB above what it holds once the OpenMP threads have started (from 0: no new mapping at all), in 1 MB steps (2 MB
for the simulation, which is built under the cap too), so that the allocation that fails falls in turn in each
phase, parallel loops included. Before the loops kept their errors (saucepan/parallel.h) the
surfacing sweep died of SIGABRT at 8 MB above its start.

Two aborts start in the libraries' code, and the sweep tells them apart:
- OpenVDB's ~Tree gathers the tree's nodes into a std::vector before it frees them, so destroying a grid allocates
  inside a noexcept destructor. Surfacing died of SIGABRT so (6 of 501 caps in 32 KB steps, one in 1 MB steps on a
  CI run) until its grids came to free their nodes first (vdb/io.h, FreeNodesFirst): that case is ours to keep
  fixed, and the sweep fails on it.
- libblosc, which compresses the file inside OpenVDB's writer, prints "Error allocating memory!" when its own
  allocation fails and then crashes on the null pointer (1 of the same 501 caps). No code of ours runs there; the
  sweep lets that one crash pass, by its message, and nothing else.

Meshing is not swept: it first reads the surface file, and libblosc, which decompresses it inside OpenVDB, prints
"Error allocating memory!" and goes on to a segmentation fault when an allocation fails there (seen at 7 MB), which
no code of ours can catch. Its own per-vertex loop runs through the same guard (vdb/mesh.cpp).
"""

import subprocess
import sys

import pytest

BLOSC_FAILED = "Error allocating memory!"  # libblosc's message before it crashes (see above)

CHILD = r"""
import resource, sys
import numpy as np
import psutil
from saucepan import _core
from tests.helpers import material, simulation

what, extra_mb, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
H = 0.0005  # particle spacing [m]
axis = np.arange(0, 0.02, H) + H / 2  # a 2 cm cube of particles
x = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
v = np.zeros_like(x)
mix = np.ones((len(x), 1), np.float32)
# start OpenMP's threads (and their malloc arenas) before the cap
_core.write_surface(out + "/warm.vdb", x[:1000], v[:1000], mix[:1000], ["a"], H / 2, H, 1.2 * H)
cap = psutil.Process().memory_info().vms + extra_mb * 2**20
resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
try:
    if what == "surface":
        _core.write_surface(out + "/s.vdb", x, v, mix, ["a"], H / 2, H, 1.2 * H)
    else:  # built under the cap too: the fill, the grid's storage, the first substeps
        sim = simulation([material("N", h=1.0, eta=1.0, density=1000.0)],
                         {"min": [0, 0, 0], "max": [0.04, 0.04, 0.04], "cell_size": 0.001,
                          "walls": {"default": "sticky"}},
                         fills=[{"shape": "box", "min": [0.01, 0.01, 0.005], "max": [0.03, 0.03, 0.02],
                                 "mixture": {"N": 1}}],
                         solver={"integrator": "projection", "threads": 2})
        sim.advance(0.01)
    print("done")
except MemoryError:
    print("MemoryError")
"""


@pytest.mark.slow
@pytest.mark.parametrize("what", ["surface", "simulation"])
def test_out_of_memory_in_a_parallel_loop_is_a_memory_error(tmp_path, what):
    outcomes = []
    for extra_mb in range(0, 25) if what == "surface" else range(0, 50, 2):
        r = subprocess.run([sys.executable, "-c", CHILD, what, str(extra_mb), str(tmp_path)], capture_output=True,
                           text=True, timeout=120)
        assert "terminate called" not in r.stderr, (what, extra_mb, r.stderr[-600:])
        if r.returncode != 0 and BLOSC_FAILED in r.stderr:
            outcomes.append("blosc")
            continue
        assert r.returncode == 0 and r.stdout.strip() in ("done", "MemoryError"), (what, extra_mb, r.returncode,
                                                                                  r.stderr[-600:])
        outcomes.append(r.stdout.strip())
    # the sweep spans both outcomes, so some cap fell inside the work
    assert "MemoryError" in outcomes, (what, outcomes)
