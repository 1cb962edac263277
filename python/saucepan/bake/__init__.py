"""The bake: a scene into a folder of OpenVDB frames, stoppable and resumable.

- :mod:`.baker`: :class:`Baker` (prepare the folder, resume, one frame after another, finish) and :func:`bake`;
- :mod:`.steps`: the worker thread each long step runs in, signals, the bounded stop;
- :mod:`.progress`: per-frame records, the time left, the JSON Lines events, durations as text;
- :mod:`.memory`: the peak memory estimate that refuses a bake that cannot fit.

The folder it writes (names, bake.json, checkpoints, the atomic writer) is :mod:`saucepan.cache`.
"""

from ..cache.folder import MANIFEST, clear_bake, frame_path, listed_files, read_manifest
from .baker import MESH_ADAPTIVITY, BakeCancelled, BakeError, Baker, BakeResult, bake, default_out, state_digest
from .memory import (FBAR_NODE_BYTES, FBAR_PARTICLE_BYTES, PROJECTION_NODE_BYTES, PROJECTION_PARTICLE_BYTES,
                     GridExtras, MemoryEstimate, available_memory, estimate_memory, grid_bytes, grid_extras,
                     node_bytes, particle_bytes)
from .progress import PROGRESS_FORMAT, Eta, FrameRecord, JsonLines, Progress, duration_text
from .steps import STOP_SECONDS, TRACE_ENV, end_process_now, interrupt_on_terminate, restore_signals

__all__ = ["MANIFEST", "clear_bake", "frame_path", "listed_files", "read_manifest", "MESH_ADAPTIVITY",
           "BakeCancelled", "BakeError", "Baker", "BakeResult", "bake", "default_out", "state_digest",
           "FBAR_NODE_BYTES", "FBAR_PARTICLE_BYTES", "PROJECTION_NODE_BYTES", "PROJECTION_PARTICLE_BYTES",
           "GridExtras", "MemoryEstimate", "available_memory", "estimate_memory", "grid_bytes", "grid_extras",
           "node_bytes", "particle_bytes",
           "PROGRESS_FORMAT", "Eta", "FrameRecord", "JsonLines", "Progress", "duration_text", "STOP_SECONDS",
           "TRACE_ENV", "end_process_now", "interrupt_on_terminate", "restore_signals"]
