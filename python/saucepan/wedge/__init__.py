"""Wedge bakes: one command bakes a series of variants of a scene on Dask distributed, locally or on a cluster.

``saucepan wedge SCENE --vary PATH=V1,V2,... --out DIR`` (or ``saucepan wedge WEDGE.json --out DIR``) makes one
scene file per variant, ``DIR/variants/NNN_<slug>.json``, and bakes each into ``DIR/NNN_<slug>/`` with
``saucepan bake`` itself: the same files, bake.json, checkpoints and resume. docs/wedge.md is the manual.

One concern a module:

- :mod:`.spec`: the variants. Field paths (``emitters[0].mixture.Ho``), ``--vary`` value lists, wedge files
  (``saucepan.wedge/1``), every variant validated as a scene before anything is written.
- :mod:`.record`: the folder and its record ``DIR/wedge.json`` (``saucepan.wedge-result/1``, written atomically by
  the client), what a run may replace, each variant's status read from its bake.json.
- :mod:`.task`: :func:`bake_variant`, a Dask task that runs ``saucepan bake`` in a subprocess under a lock.
- :mod:`.child`: that subprocess, ``python -m saucepan.wedge.child PPID bake ...``, dying with its worker.
- :mod:`.shape`: the shape of wedge.json, checked by every reader.
- :mod:`.engine`: Dask distributed (an embedded LocalCluster or a running scheduler), one bake per worker, and the
  recorder of the tasks' events into wedge.json.
- :mod:`.run`: :func:`run_wedge`, a run, and its bounded stop.
- :mod:`.compare`: the contact sheet and the fronts.

The command line is :mod:`saucepan.cli.wedge`; nothing here imports :mod:`saucepan.cli` (the child imports it
when it runs), so there is no import circle.
"""

from .compare import COMPARE_FRAMES, check_axis, compare
from .engine import MAX_WORKERS_PER_CORE, RESOURCE, Engine, default_workers, local_workers
from .record import (CANCEL, COMPARE, LOCK, LOG, RESULT, RESULT_FORMAT, VARIANTS, new_result, prepare_folder,
                     read_result, save_result, status, write_variants)
from .run import WedgeStopped, run_wedge
from .spec import (MAX_VARIANTS, MAX_VARIANTS_LIMIT, WEDGE, WEDGE_FORMAT, Variant, Wedge, format_path,
                   is_wedge_file, load_wedge, parse_path, parse_value, parse_vary, set_path, slug, split_values,
                   wedge_from_scene)
from .task import LOCK_WAIT_S, STOP_WAIT_S, WedgeError, bake_variant

__all__ = ["WEDGE_FORMAT", "RESULT_FORMAT", "RESULT", "VARIANTS", "COMPARE", "LOCK", "LOG", "CANCEL", "MAX_VARIANTS",
           "MAX_VARIANTS_LIMIT", "RESOURCE", "LOCK_WAIT_S", "STOP_WAIT_S", "COMPARE_FRAMES", "WEDGE", "WedgeError",
           "Variant", "Wedge", "parse_path", "format_path", "set_path", "split_values", "parse_value", "parse_vary",
           "slug", "wedge_from_scene", "load_wedge", "is_wedge_file", "read_result", "save_result", "new_result",
           "prepare_folder", "write_variants", "status", "bake_variant", "Engine", "default_workers", "run_wedge",
           "compare", "check_axis", "local_workers", "MAX_WORKERS_PER_CORE", "WedgeStopped"]
