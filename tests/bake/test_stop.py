"""Every stop honoured (issue 11, item 2): SIGINT and SIGTERM end ``saucepan bake`` within 2 s in every phase of a
bake: the scene's setup (a mesh collider's voxelisation), stepping, surfacing, writing the surface file, writing the
points, the mesh output, checkpointing.

Each test lands its signal inside the phase: SAUCEPAN_TRACE_PHASES reports each step's start on stderr, and a write
is caught by its temporary file. After the stop: exit status 130, one line saying what is intact, bake.json
"cancelled", every finished frame's files whole, the frame that was being written not counted as finished, and
--resume writes the frames an uninterrupted bake writes. The core's long calls are tested on their own too: a
cancelled CancelToken stops each of them and leaves no file."""

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from saucepan import _core
from saucepan.bake import MANIFEST, STOP_SECONDS, TRACE_ENV, BakeCancelled, Baker, frame_path, read_manifest
from saucepan.meshio import read_ply
from saucepan.scene import SCENE_FORMAT, parse_scene

from tests.helpers import SAUCEPAN, box_mesh, run_cli, write_scene

#: So soft (kappa 100 Pa, mu 10 Pa) that a frame at 1000 fps is one substep of dt_max = 1 ms: these scenes spend
#: their time in the phase a test stops, not in stepping.
SOFT = {"label": "Soft", "h": 1, "eta": 0.01, "sigma_y": 0, "density": 1000, "kappa": 100, "mu": 10}


def soft_scene(name, domain_max, cell, fill_min, fill_max, frames=2, **extra):
    d = {"format": SCENE_FORMAT, "name": name, "units": "SI",
         "time": {"fps": 1000, "frame_start": 1, "frame_end": frames},
         "domain": {"min": [0, 0, 0], "max": domain_max, "cell_size": cell, "gravity": [0, 0, 0]},
         "materials": [SOFT],
         "fills": [{"shape": "box", "min": fill_min, "max": fill_max, "mixture": {"Soft": 1}}],
         "output": {"checkpoint_every": 1}}
    for k, v in extra.items():
        d[k] = {**d[k], **v} if isinstance(d.get(k), dict) else v
    return d


def surface_scene():
    """Surfacing that takes seconds (voxels of cell_size / 16, a band of 32 voxels each side, 12 smoothing passes)
    of 216 particles, with its mesh: about 3 s a frame on a shared 2-core machine, 1.3 MB surface files."""
    return soft_scene("surfacing", [0.04] * 3, 0.002, [0.017] * 3, [0.023] * 3,
                      surfacing={"voxel_size": 0.000125, "smoothing_radius": 0.0007, "half_width": 32},
                      output={"mesh": True})


def state_scene():
    """A million particles and no surface: a frame's points file is 40 MB and its checkpoint 380 MB."""
    return soft_scene("big state", [0.1, 0.1, 0.05], 0.001, [0, 0, 0], [0.1, 0.1, 0.0125], frames=3,
                      output={"surface": False})


class Bake:
    """``saucepan bake`` in a subprocess, with SAUCEPAN_TRACE_PHASES on; a thread reads its stderr lines."""

    def __init__(self, scene_path, out, *extra):
        env = dict(os.environ, **{TRACE_ENV: "1", "SAUCEPAN_PROGRESS": "lines"})
        self.proc = subprocess.Popen([str(SAUCEPAN), "bake", str(scene_path), "--out", str(out), *map(str, extra)],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.signalled_at: float | None = None

    def _read(self):
        with self.proc.stderr:
            for line in self.proc.stderr:
                self.lines.append(line.rstrip("\n"))

    def phases(self) -> list[tuple[str, float]]:
        """(step, time.monotonic() it started) of every trace line so far (CLOCK_MONOTONIC is the machine's)."""
        out = []
        for line in list(self.lines):
            if line.startswith("saucepan: trace: "):
                words = line[len("saucepan: trace: "):].split()
                out.append((" ".join(words[:-3]), float(words[-1])))
        return out

    def wait_for(self, ready, what, timeout=240.0):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if ready():
                return
            if self.proc.poll() is not None:
                self._reader.join(5)
                raise AssertionError(f"the bake ended before {what}:\n" + "\n".join(self.lines))
            time.sleep(0.001)
        self.proc.kill()
        raise AssertionError(f"the bake did not get to {what} in {timeout:g} s")

    def wait_phase(self, step, delay=0.0):
        """Wait until @a step (e.g. 'surface frame 2') starts, then @a delay [s] more."""
        self.wait_for(lambda: any(s == step for s, _ in self.phases()), step)
        time.sleep(delay)

    def stop(self, sig=signal.SIGTERM) -> float:
        """Send @a sig; returns the seconds until the process has ended."""
        self.signalled_at = time.monotonic()
        self.proc.send_signal(sig)
        self.proc.wait(timeout=60)
        seconds = time.monotonic() - self.signalled_at
        self._reader.join(10)
        return seconds

    @property
    def stderr(self) -> str:
        return "\n".join(self.lines)

    def running_at_signal(self) -> str:
        """The step that had started last when the signal was sent."""
        return [s for s, t in self.phases() if t <= self.signalled_at][-1]

    def started_after_signal(self) -> list[str]:
        return [s for s, t in self.phases() if t > self.signalled_at]


def assert_stopped(b: Bake, seconds: float, out: Path, step: str, finished: list[int] | None,
                   kinds=("surface", "particles")):
    """What every stop leaves: exit 130 within STOP_SECONDS, one message, the stopped step the one running at the
    signal, bake.json cancelled and listing just the @a finished frames (None: the bake never started), each with
    its files whole."""
    assert b.proc.returncode == 130, b.stderr
    assert seconds < STOP_SECONDS, f"{step}: the stop took {seconds:.2f} s\n{b.stderr}"
    assert "Traceback" not in b.stderr and "internal error" not in b.stderr, b.stderr
    messages = [line for line in b.lines if line.startswith("saucepan: ") and "trace:" not in line]
    assert len(messages) == 1 and messages[0].startswith("saucepan: cancelled"), b.stderr
    assert b.running_at_signal() == step, b.stderr
    assert set(b.started_after_signal()) <= {f"stop-checkpoint frame {finished[-1]}" if finished else ""}, b.stderr
    if finished is None:
        return
    assert "--resume continues" in messages[0]
    m = read_manifest(out)
    assert m["status"] == "cancelled" and m["completed"] == finished, m
    assert f"finished frames {finished[0]}-{finished[-1]} are intact" in messages[0]
    for f in m["completed"]:  # whole files: each reads back
        for kind in kinds:
            p = frame_path(out, kind, f)
            if kind == "mesh":
                assert len(read_ply(p)[1]) > 0
            else:
                assert _core.vdb_grid_names(str(p))


def assert_no_files_of(out, f):
    """The frame being written at the stop keeps none of its files, whole or part, and bake.json lists none."""
    assert [q.name for q in out.glob(f"*_{f:04d}.*")] == [] and not list(out.glob("*.tmp"))
    assert read_manifest(out)["writing"] is None


def frames_of(out):
    """Per frame: the state hash, and the content of each file (level set and points as arrays, the mesh's bytes)."""
    m = read_manifest(out)
    got = {}
    for k, rec in m["frames"].items():
        f = int(k)
        files = {}
        if frame_path(out, "surface", f).exists():
            d = _core.read_level_set(str(frame_path(out, "surface", f)))
            files["surface"] = (d.positions.tobytes(), d.values.tobytes())
        if frame_path(out, "particles", f).exists():
            d = _core.read_points(str(frame_path(out, "particles", f)))
            order = np.argsort(d.ids)
            files["particles"] = (d.positions[order].tobytes(), d.velocities[order].tobytes())
        if frame_path(out, "mesh", f).exists():
            files["mesh"] = frame_path(out, "mesh", f).read_bytes()
        got[f] = (rec["state_sha256"], files)
    return got


def assert_resumes_as(scene_path, out, reference):
    r = run_cli("bake", scene_path, "--out", out, "--resume")
    assert r.returncode == 0, r.stderr
    assert read_manifest(out)["status"] == "done"
    assert frames_of(out) == reference
    leftovers = [p.name for p in out.rglob("*") if ".tmp" in p.name]
    assert leftovers == []


def bake_reference(tmp_path_factory, name, d):
    tmp = tmp_path_factory.mktemp(name)
    p = write_scene(tmp, d)
    r = run_cli("bake", p, "--out", tmp / "out")
    assert r.returncode == 0, r.stderr
    return frames_of(tmp / "out")


@pytest.fixture(scope="module")
def surface_reference(tmp_path_factory):
    return bake_reference(tmp_path_factory, "surface_ref", surface_scene())


@pytest.fixture(scope="module")
def state_reference(tmp_path_factory):
    return bake_reference(tmp_path_factory, "state_ref", state_scene())


# --- the command line, phase by phase -------------------------------------------------------------------------------

def test_a_stop_while_a_mesh_collider_is_voxelised_ends_the_bake_before_it_starts(tmp_path):
    """A 3 cm box mesh at 125 um voxels: OpenVDB's meshToVolume fills 14 million voxels of inside for about 10 s;
    its interrupter polls our token, so the bake ends at once, having written nothing."""
    v, t = box_mesh(0.005, 0.03)
    d = soft_scene("mesh collider", [0.04] * 3, 0.002, [0.018] * 3, [0.022] * 3,
                   colliders=[{"shape": "mesh", "vertices": v, "triangles": t, "voxel_size": 0.000125}])
    p = write_scene(tmp_path, d)
    out = tmp_path / "out"
    b = Bake(p, out)
    b.wait_phase("setup", delay=0.5)
    seconds = b.stop(signal.SIGTERM)
    assert_stopped(b, seconds, out, "setup", None)
    assert "cancelled before the bake started; nothing was written" in b.stderr
    assert not out.exists()  # the folder is made after the scene is built


def test_a_stop_while_stepping_ends_within_a_substep(tmp_path):
    """The solver polls the stop between substeps (under a millisecond each here, about 3000 a frame: 1.4 s a frame
    on an idle machine, so the signal 0.3 s into frame 2 lands in its stepping however fast the machine is; at
    50 fps a frame took 0.28 s on CI and the signal landed in frame 3)."""
    d = soft_scene("stepping", [0.02] * 3, 0.002, [0.005] * 3, [0.015] * 3, frames=3,
                   materials=[{**SOFT, "kappa": 1e6, "mu": 1e5}], time={"fps": 10},
                   solver={"integrator": "explicit"})  # its substep follows kappa: about 3000 a frame
    p = write_scene(tmp_path, d)
    out = tmp_path / "out"
    b = Bake(p, out)
    b.wait_phase("stepping frame 2", delay=0.3)
    seconds = b.stop(signal.SIGTERM)
    assert_stopped(b, seconds, out, "stepping frame 2", [1])
    assert read_manifest(out)["checkpoints"] == [1]  # the last finished frame's state, saved by the stop


@pytest.mark.slow
def test_sigint_while_surfacing_ends_the_bake_and_resume_matches(surface_reference, tmp_path):
    p = write_scene(tmp_path, surface_scene())
    out = tmp_path / "out"
    b = Bake(p, out)
    b.wait_phase("surface frame 2", delay=0.3)
    seconds = b.stop(signal.SIGINT)
    assert_stopped(b, seconds, out, "surface frame 2", [1], kinds=("surface", "particles", "mesh"))
    assert not frame_path(out, "surface", 2).exists()
    assert not list(out.glob("*.tmp"))  # the surfacing's writer left nothing behind
    assert_resumes_as(p, out, surface_reference)


@pytest.mark.slow
def test_a_stop_while_the_surface_file_is_written_keeps_no_part_of_it(surface_reference, tmp_path):
    p = write_scene(tmp_path, surface_scene())
    out = tmp_path / "out"
    b = Bake(p, out)
    tmp = frame_path(out, "surface", 2).with_name("surface_0002.vdb.tmp")
    b.wait_for(tmp.exists, "writing surface_0002.vdb")
    seconds = b.stop(signal.SIGTERM)
    assert_stopped(b, seconds, out, "surface frame 2", [1], kinds=("surface", "particles", "mesh"))
    assert not tmp.exists()
    assert_resumes_as(p, out, surface_reference)


@pytest.mark.slow
def test_a_stop_while_meshing_ends_the_bake_and_resume_matches(surface_reference, tmp_path):
    p = write_scene(tmp_path, surface_scene())
    out = tmp_path / "out"
    b = Bake(p, out)
    b.wait_phase("mesh frame 2")
    seconds = b.stop(signal.SIGTERM)
    assert_stopped(b, seconds, out, "mesh frame 2", [1], kinds=("surface", "particles", "mesh"))
    assert_no_files_of(out, 2)
    assert_resumes_as(p, out, surface_reference)


@pytest.mark.slow
def test_a_stop_while_the_points_are_written_keeps_no_part_of_them(state_reference, tmp_path):
    p = write_scene(tmp_path, state_scene())
    out = tmp_path / "out"
    b = Bake(p, out)
    tmp = frame_path(out, "particles", 2).with_name("particles_0002.vdb.tmp")
    b.wait_for(tmp.exists, "writing particles_0002.vdb")
    seconds = b.stop(signal.SIGTERM)
    assert_stopped(b, seconds, out, "points frame 2", [1], kinds=("particles",))
    assert not tmp.exists() and not frame_path(out, "particles", 2).exists()
    assert_resumes_as(p, out, state_reference)


@pytest.mark.slow
def test_a_stop_while_checkpointing_ends_in_time_and_a_second_signal_changes_nothing(state_reference, tmp_path):
    """A 380 MB checkpoint is hashed and written in 64 MiB pieces, each asking the stop first; the stop's own
    checkpoint of the last finished frame is written only if it can be within the 2 s (else --resume starts from an
    older one). A second SIGTERM while the bake stops is ignored: bake.json still ends up cancelled."""
    p = write_scene(tmp_path, state_scene())
    out = tmp_path / "out"
    b = Bake(p, out)
    b.wait_for(lambda: any(q.name.startswith(".frame_0002.ckpt.tmp") for q in (out / "checkpoints").glob(".*")),
               "writing checkpoints/frame_0002.ckpt")
    t0 = time.monotonic()
    b.proc.send_signal(signal.SIGTERM)
    time.sleep(0.05)
    b.signalled_at = t0  # the first signal's time
    b.proc.send_signal(signal.SIGTERM)
    b.proc.wait(timeout=60)
    seconds = time.monotonic() - t0
    b._reader.join(10)
    # frame 2's files were all written before its checkpoint: it is finished, and the stop checkpoints it
    assert_stopped(b, seconds, out, "checkpoint frame 2", [1, 2], kinds=("particles",))
    m = read_manifest(out)
    assert m["checkpoints"] in ([], [2]) and not list((out / "checkpoints").glob(".frame_0002*"))
    if not m["checkpoints"]:  # a 380 MB checkpoint may not fit in the 2 s; frame 1's came before it: none
        assert "frame 2 was not checkpointed" in b.stderr and "--resume starts from the first frame" in b.stderr
    assert_resumes_as(p, out, state_reference)


# --- the library: cancel() from another thread, and a step left behind ----------------------------------------------

def _cancel_when(baker, ready, delay):
    """Call baker.cancel() from another thread @a delay [s] after @a ready() first holds; returns the list that
    gets the time.monotonic() of the call."""
    at = []

    def watch():
        while not ready():
            time.sleep(0.005)
        time.sleep(delay)
        at.append(time.monotonic())
        baker.cancel()

    threading.Thread(target=watch, daemon=True).start()
    return at


@pytest.mark.slow
def test_cancel_while_surfacing_stops_the_surfacing_at_once(tmp_path):
    """Baker.cancel() from another thread (no signal) stops the surfacing through the token within a fraction of a
    second, not when the surfacing ends, and leaves no surface file."""
    s = parse_scene(surface_scene(), tmp_path, str(tmp_path / "s.json"))
    sim, sf = s.simulation(), s.surfacing
    t = time.monotonic()
    _core.write_surface(str(tmp_path / "alone.vdb"), sim.positions, sim.velocities, sim.dynamic_mixture, ["Soft"],
                        sf.voxel_size, sf.particle_spacing, sf.smoothing_radius, half_width=sf.half_width)
    alone = time.monotonic() - t  # what frame 1's surfacing takes: 0.9-1 s idle, about 3 s under load
    assert alone > 0.6
    out = tmp_path / "out"
    baker = Baker(s, out)
    at = _cancel_when(baker, (out / MANIFEST).exists, 0.1)  # bake.json is written just before frame 1's surfacing
    with pytest.raises(BakeCancelled, match="no frame was finished"):
        baker.run()
    assert time.monotonic() - at[0] < min(0.25, alone - 0.35)  # at once, not when the surfacing would end
    assert not baker.abandoned and read_manifest(out)["status"] == "cancelled"
    assert not list(out.glob("surface_*"))


@pytest.mark.slow
def test_a_stop_just_after_a_frames_mesh_was_renamed_into_place_removes_the_frames_files(surface_reference,
                                                                                         tmp_path, monkeypatch):
    """CI's race: the stop came after write_mesh had renamed mesh_0002.ply into place but before the bake saw the
    step end. The frame is not finished (its digest never ran), so its whole surface and mesh files go too, and
    --resume writes the frames an uninterrupted bake writes. The stop is landed in that window on purpose: the real
    write_mesh, then cancel() before call() returns."""
    p = write_scene(tmp_path, surface_scene())
    s = parse_scene(surface_scene(), tmp_path, str(p))
    out = tmp_path / "out"
    baker = Baker(s, out)
    write_mesh = _core.write_mesh

    def then_stop(surface, mesh, *args, **kw):
        r = write_mesh(surface, mesh, *args, **kw)
        if mesh.endswith("mesh_0002.ply"):
            assert Path(mesh).exists()  # whole and in place: the window the stop lands in
            baker.cancel()
        return r

    monkeypatch.setattr(_core, "write_mesh", then_stop)
    with pytest.raises(BakeCancelled, match="finished frames 1-1 are intact"):
        baker.run()
    monkeypatch.undo()
    m = read_manifest(out)
    assert m["status"] == "cancelled" and m["completed"] == [1]
    assert_no_files_of(out, 2)
    assert all(frame_path(out, k, 1).exists() for k in ("surface", "particles", "mesh"))
    assert_resumes_as(p, out, surface_reference)


@pytest.mark.slow
def test_a_bounded_stop_leaves_a_step_that_cannot_stop_behind(tmp_path):
    """With stop_seconds (the command line's 2 s), a step that does not stop within half of it is left behind: the
    bake ends at once all the same, bake.json cancelled, ``abandoned`` set (the command line then ends its process),
    and the stop's checkpoint is skipped when it could not be written in time. Here the step is a solver substep of
    a million particles (about a second), which polls the stop only when it ends."""
    s = parse_scene(state_scene(), tmp_path, str(tmp_path / "s.json"))
    out = tmp_path / "out"
    frames = []
    baker = Baker(s, out, progress=lambda p: frames.append(p.frame), stop_seconds=0.6)
    at = _cancel_when(baker, lambda: frames == [1], 0.02)  # early in frame 2's stepping
    with pytest.raises(BakeCancelled) as e:
        baker.run()
    seconds = time.monotonic() - at[0]
    try:
        assert baker.abandoned and seconds < 0.6, seconds
        assert "finished frames 1-1 are intact" in str(e.value)
        assert "frame 1 was not checkpointed" in str(e.value)  # 380 MB are not hashed and written in 0.4 s
        m = read_manifest(out)
        assert m["status"] == "cancelled" and m["completed"] == [1] and m["checkpoints"] == []
    finally:  # the substep left behind sees the cancel when it ends
        for t in threading.enumerate():
            if t.name.startswith("saucepan-"):
                t.join(60)


# --- no stop path reaches std::terminate (issue 31: SIGABRT instead of exit 130 on a busy machine) -----------------

def test_a_stop_that_lands_while_a_steps_thread_starts_waits_for_the_step(monkeypatch):
    """The bake's abort: SIGTERM right after a step's trace line landed inside Thread.start(), raised
    KeyboardInterrupt there, and the bake ended at once while the step ran on in the core. Now a signal while a
    worker starts only passes the stop on: the step is waited for and call() raises Cancelled, not
    KeyboardInterrupt, with no worker left running."""
    from saucepan.bake.steps import Steps

    steps = Steps(stop_seconds=2.0)
    previous = steps.install_signals()
    start = threading.Thread.start

    def start_after_a_signal(thread):
        os.kill(os.getpid(), signal.SIGTERM)  # its handler runs at this function's next bytecode, before start
        time.sleep(0.01)
        start(thread)

    done = []

    def step():
        time.sleep(0.2)
        done.append(True)

    monkeypatch.setattr(threading.Thread, "start", start_after_a_signal)
    try:
        with pytest.raises(_core.Cancelled):
            steps.call("mesh", 2, step)
    finally:
        monkeypatch.undo()
        from saucepan.bake.steps import restore_signals
        restore_signals(previous)
    assert done == [True] and steps.stopped and not steps.running() and not steps.abandoned


FINALISING_WHILE_IN_THE_CORE = """
import gc, sys, threading, time
sys.path.insert(0, {root!r})
from saucepan import _core
from tests.helpers import box_mesh

token = _core.CancelToken()
v, t = box_mesh(0.005, 0.03)

def voxelise():
    try:
        _core.mesh_sdf(v, t, 0.000125, cancel=token)  # about 10 s, polling the token
    except _core.Cancelled:
        pass

class CancelWhileFinalising:
    # collected by the garbage collection of Python's finalisation: the core call then ends while no thread may
    # take the GIL back (the names it uses are bound here: module globals are gone by then)
    def __del__(self, token=token, time=time):
        token.cancel()
        time.sleep(2.0)

gc.disable()
k = CancelWhileFinalising()
k.cycle = k
del k  # garbage in a cycle: collected only once Python finalises
threading.Thread(target=voxelise, daemon=True).start()
time.sleep(0.5)  # the worker is in the core, the GIL released
sys.exit(0)
"""


@pytest.mark.slow
def test_a_worker_thread_in_the_core_while_python_finalises_does_not_abort_the_process(tmp_path):
    """A daemon thread whose core call ends while Python finalises: Python 3.11 ends such a thread with
    pthread_exit when it takes the GIL back, and py::gil_scoped_release did so from a noexcept destructor, which is
    std::terminate ("terminate called without an active exception", SIGABRT). The bindings' withoutGil takes the
    GIL back by a plain call and, during finalisation, lets the thread wait for the process to end instead."""
    script = tmp_path / "finalise.py"
    script.write_text(FINALISING_WHILE_IN_THE_CORE.format(root=str(Path(__file__).resolve().parents[2])))
    r = subprocess.run([os.sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, (r.returncode, r.stderr)
    assert "terminate called" not in r.stderr
