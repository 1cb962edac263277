"""A bake in a separate process: ``<python> -m saucepan bake SCENE --out DIR --progress-json FD``. Blender stays
responsive and survives a solver crash. Progress comes from the bake's structured channel, one JSON object per event
(start, frame, finished, error; format saucepan.progress/1, docs/scenes.md) on a pipe of its own, not from its
human-readable log. cancel() sends SIGINT, which the bake answers by checkpointing the last finished frame and exiting
with status 130 (finished frames stay valid). No bpy here."""

import json
import os
import re
import signal
import subprocess
import threading
import time

PROGRESS_FILE = ".saucepan-progress.jsonl"  # where the events go where pipes cannot be inherited (Windows)

# The bake's messages name command-line flags and scene-file fields; the panel has buttons and settings instead.
_UI_WORDS = [
    (r"pass --resume to continue it or --overwrite to bake it anew",
     "press Resume to continue it, or Free Bake and then Bake to bake it anew"),
    (r"pass --overwrite to replace (it|them) or bake into another folder",
     r"Free Bake to replace \1, or choose another Cache folder"),
    (r"so bake into another folder", "so choose another Cache folder"),
    (r"--resume continues once it is fixed", "Resume continues once it is fixed"),
    (r"--resume continues", "Resume continues"),
    (r"^--out (.*?): ", r"Cache folder \1: "),
    (r"^--frames: ", "Frame range: "),
    (r"\(domain\.cell_size\)", "(the domain's Cell Size)"),
    (r"\(solver\.moduli_scale\)", "(the domain's Moduli Scale)"),
    (r"see 'saucepan presets list'", "see Add Constituent's list"),
    (r"--overwrite", "Free Bake"),
    (r"--resume", "Resume"),
]


def ui_message(text):
    """A bake message in the panel's words: its flags become the buttons and settings that do the same."""
    for pattern, repl in _UI_WORDS:
        text = re.sub(pattern, repl, text)
    return text


def duration_text(seconds):
    """A time left [s] as an artist reads it: "45 s", "3 min 20 s", "1 h 05 min"; "-" before it is known. The
    command line's formatter in words (saucepan.bake.progress.duration_text), imported once saucepan is."""
    from saucepan.bake.progress import duration_text as text

    return text(seconds, words=True)


def progress_lines(job):
    """The bake's progress in short lines (the panel's and the status bar's): the frame and count, the time left
    (the bake's own estimate, from its recent frames' rate), and its substeps per second and particles."""
    lines = [f"Frame {job.frame if job.frame is not None else '-'} ({job.done}/{job.total})",
             f"ETA {duration_text(job.eta_s)}"]
    if job.substeps_per_s:
        lines.append(f"{job.substeps_per_s:,.0f} substeps/s")
    if job.particles:
        lines.append(f"{job.particles:,} particles")
    return lines


class BakeJob:
    def __init__(self, python, scene_path, out, resume=False, threads=None, python_path=None):
        self.cmd = [python, "-m", "saucepan", "bake", scene_path, "--out", out]
        if resume:
            self.cmd.append("--resume")
        if threads:
            self.cmd += ["--threads", str(threads)]
        self.out = out
        self.python_path = python_path  # the bake's PYTHONPATH (the extension's wheels), or None for none
        self.lines = []          # the bake's human-readable output, for a failure that sends no event
        self.events = []         # every event received, in order
        self.error = ""          # in the panel's words
        self.frame = None        # the last finished frame
        self.done = 0            # frames written so far
        self.total = 0           # frames this bake writes
        self.eta_s = None        # the bake's own estimate of the time left [s]
        self.substeps_per_s = None
        self.particles = None
        self.finished = False    # the bake sent "finished"
        self.cancelled = False
        self.started = time.time()
        self._proc = None
        self._threads = []

    def start(self):
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)  # Blender's paths are not the bake's ...
        if self.python_path:
            env["PYTHONPATH"] = self.python_path  # ... but the extension's wheels are
        env.setdefault("OPENBLAS_NUM_THREADS", "1")
        use_pipe = os.name == "posix"
        rfd = wfd = None
        cmd = list(self.cmd)
        if use_pipe:
            rfd, wfd = os.pipe()
            cmd += ["--progress-json", str(wfd)]
        else:
            events_path = os.path.join(self.out, PROGRESS_FILE)
            try:
                os.makedirs(self.out, exist_ok=True)
                open(events_path, "w").close()
            except OSError as e:
                self.error = f"Cache folder {self.out}: cannot write ({e.strerror or e})"
                return self
            cmd += ["--progress-json", events_path]
        try:
            self._proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                          env=env, bufsize=1, pass_fds=(wfd,) if use_pipe else ())
        except OSError as e:
            self.error = f"cannot run {cmd[0]}: {e.strerror or e} (set the add-on's Python preference)"
            if use_pipe:
                os.close(rfd)
            return self
        finally:
            if use_pipe:
                os.close(wfd)  # the bake holds the write end now: the pipe ends when the bake does
        events = os.fdopen(rfd, encoding="utf-8") if use_pipe else None
        self._spawn(self._read_output)
        self._spawn(self._read_pipe if use_pipe else self._tail_file, events or events_path)
        return self

    def _spawn(self, target, *args):
        t = threading.Thread(target=target, args=args, daemon=True)
        t.start()
        self._threads.append(t)

    def _read_output(self):
        for line in self._proc.stdout:
            self.lines.append(line.rstrip("\n"))
        self._proc.stdout.close()

    def _read_pipe(self, f):
        with f:
            for line in f:
                self._line(line)

    def _tail_file(self, path):
        """Follow the events file until the bake has exited and every line is read."""
        with open(path, encoding="utf-8") as f:
            pending = ""
            while True:
                chunk = f.read()
                if chunk:
                    pending += chunk
                    *whole, pending = pending.split("\n")
                    for line in whole:
                        self._line(line)
                elif self._proc.poll() is not None:
                    break
                else:
                    time.sleep(0.1)

    def _line(self, line):
        line = line.strip()
        if not line:
            return
        try:
            e = json.loads(line)
        except ValueError:
            return
        self.events.append(e)
        kind = e.get("event")
        if kind == "start":
            self.total = e.get("total", 0)
        elif kind == "frame":
            self.frame, self.total = e.get("frame"), e.get("total", self.total)
            self.done = e.get("index", self.done)
            self.eta_s, self.substeps_per_s = e.get("eta_s"), e.get("substeps_per_s")
            self.particles = e.get("particles")
        elif kind == "finished":
            self.finished = True
        elif kind == "error":
            self.error = ui_message(e.get("message", ""))

    @property
    def running(self):
        return self._proc is not None and self._proc.poll() is None

    @property
    def returncode(self):
        return None if self._proc is None else self._proc.poll()

    @property
    def progress(self):
        return self.done / self.total if self.total else 0.0

    def cancel(self):
        if self.running:
            self.cancelled = True
            self._proc.send_signal(signal.SIGINT)

    def wait(self, timeout=None):
        if self._proc is None:
            return -1
        rc = self._proc.wait(timeout)
        for t in self._threads:
            t.join(5)
        if rc not in (0, 130) and not self.error:
            tail = [ln for ln in self.lines if ln.strip()][-3:]
            self.error = f"the bake process failed (status {rc}): " + " / ".join(tail)
        return rc
