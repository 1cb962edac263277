"""What a bake leaves on disk and how every part of saucepan reads and writes it: the bake folder and its record
(:mod:`.folder`), checkpoints (:mod:`.checkpoint`) and the one atomic writer (:mod:`.atomic`)."""

from .atomic import atomic_file, write_atomic
from .checkpoint import CHECKPOINTS
from .folder import (BAKE_FORMAT, FRAME_KINDS, MANIFEST, NoBake, clear_bake, frame_path, listed_files, open_bake,
                     read_manifest)

__all__ = ["BAKE_FORMAT", "CHECKPOINTS", "FRAME_KINDS", "MANIFEST", "NoBake", "atomic_file", "clear_bake",
           "frame_path", "listed_files", "open_bake", "read_manifest", "write_atomic"]
