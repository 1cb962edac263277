"""A bake in a separate process: ``<python> -m saucepan bake SCENE --out DIR``. Blender stays responsive and survives a
solver crash. Progress comes from the bake's log lines; cancel() sends SIGINT, which the bake answers by checkpointing
the last finished frame and exiting with status 130 (finished frames stay valid). No bpy here."""

import os
import re
import signal
import subprocess
import threading
import time

_FRAME = re.compile(r"^frame (-?\d+) \((\d+)/(\d+)\)")


class BakeJob:
    def __init__(self, python, scene_path, out, resume=False, threads=None):
        self.cmd = [python, "-m", "saucepan", "bake", scene_path, "--out", out]
        if resume:
            self.cmd.append("--resume")
        if threads:
            self.cmd += ["--threads", str(threads)]
        self.out = out
        self.lines = []
        self.error = ""
        self.frame = None
        self.done = 0
        self.total = 0
        self.cancelled = False
        self.started = time.time()
        self._proc = None
        self._reader = None

    def start(self):
        env = dict(os.environ)
        env.pop("PYTHONPATH", None)  # Blender's paths are not the bake's
        env.setdefault("OPENBLAS_NUM_THREADS", "1")
        try:
            self._proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                          env=env, bufsize=1)
        except OSError as e:
            self.error = f"cannot run {self.cmd[0]}: {e.strerror or e} (set the add-on's Python preference)"
            return self
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        return self

    def _read(self):
        for line in self._proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            m = _FRAME.match(line)
            if m:
                self.frame, self.done, self.total = int(m.group(1)), int(m.group(2)), int(m.group(3))
            elif line.startswith("saucepan: error: "):
                self.error = line[len("saucepan: error: "):]
            elif line.startswith("saucepan: cancelled"):
                self.error = line[len("saucepan: "):]
        self._proc.stdout.close()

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
        if self._reader is not None:
            self._reader.join(5)
        if rc not in (0, 130) and not self.error:
            tail = [ln for ln in self.lines if ln.strip()][-3:]
            self.error = f"the bake process failed (status {rc}): " + " / ".join(tail)
        return rc
