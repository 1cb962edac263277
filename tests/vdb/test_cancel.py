"""The core's long calls stop when asked (issue 11, item 2): each takes a ``_core.CancelToken`` as ``cancel=`` and
raises ``Cancelled`` soon after its ``cancel()``, leaving no file and no temporary file behind. The bake runs them in
a worker thread and cancels the token when it takes SIGINT or SIGTERM (tests/bake/test_stop.py)."""

import threading
import time

import numpy as np
import pytest

from saucepan import _core

from tests.helpers import box_mesh, material, simulation


def _particles(n=2000, seed=0):
    x = np.random.default_rng(seed).random((n, 3)) * 0.01
    return x, np.zeros_like(x), np.full((n, 2), 0.5, np.float32)


def _cancelled():
    t = _core.CancelToken()
    t.cancel()
    return t


CALLS = {
    "write_surface": lambda d, tok: _core.write_surface(str(d / "s.vdb"), *_particles(), ["A", "B"], 0.0005, 0.0005,
                                                        0.0005, cancel=tok),
    "write_points": lambda d, tok: _core.write_points(str(d / "p.vdb"), *_particles(), np.arange(2000, dtype=np.uint64),
                                                      ["A", "B"], 0.001, cancel=tok),
    "write_mesh": lambda d, tok: _core.write_mesh(str(d / "m.vdb"), str(d / "m.ply"), cancel=tok),
    "mesh_sdf": lambda d, tok: _core.mesh_sdf(*box_mesh(0.0, 0.01), 0.0005, cancel=tok),
    "add_fill": lambda d, tok: _simulation().add_fill(_core.SphereSdf([0.01] * 3, 0.005), mixture=[1.0], cancel=tok),
    "save_state": lambda d, tok: _simulation(fill=True).save_state(cancel=tok),
}


def _simulation(fill=False):
    fills = [{"shape": "sphere", "center": [0.01] * 3, "radius": 0.005, "mixture": {"M": 1}}] if fill else []
    return simulation([material()], {"min": [0, 0, 0], "max": [0.02] * 3, "cell_size": 0.002}, fills).core


@pytest.mark.parametrize("name", sorted(CALLS))
def test_every_long_core_call_stops_on_a_cancelled_token_and_leaves_no_file(name, tmp_path):
    _core.write_surface(str(tmp_path / "m.vdb"), *_particles(), ["A", "B"], 0.0005, 0.0005, 0.0005)  # to mesh
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(_core.Cancelled, match="cancelled"):
        CALLS[name](tmp_path, _cancelled())
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no file, no temporary file
    token = _core.CancelToken()
    CALLS[name](tmp_path, token)  # the same call with a token nobody cancelled runs to its end
    assert not token.cancelled


def test_a_stop_while_a_vdb_file_is_written_deletes_its_temporary_file(tmp_path):
    """The writer polls the token at every write to the stream (OpenVDB's Archive writes node by node): a stop that
    comes while the file is written throws Cancelled out of OpenVDB's writer and deletes the temporary file; the
    file is never renamed into place."""
    x, v, mix = _particles(600_000, seed=1)
    path = tmp_path / "p.vdb"
    tmp = tmp_path / "p.vdb.tmp"
    token = _core.CancelToken()
    err = []

    def write():
        try:
            _core.write_points(str(path), x * 3, v, mix, np.arange(len(x), dtype=np.uint64), ["A", "B"], 0.0005,
                               cancel=token)
        except BaseException as e:
            err.append(e)

    w = threading.Thread(target=write)
    w.start()
    while w.is_alive() and not tmp.exists():
        time.sleep(0.0005)
    size = tmp.stat().st_size if tmp.exists() else None
    t = time.monotonic()
    token.cancel()
    w.join()
    assert size is not None, "the write ended before it was seen"
    assert time.monotonic() - t < 0.5
    assert len(err) == 1 and isinstance(err[0], _core.Cancelled), err
    assert not tmp.exists() and not path.exists()
