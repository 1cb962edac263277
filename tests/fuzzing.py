"""The fuzzing harness of tests/cli/test_fuzz_commands.py: odd values, damaged files, a fresh world per example
(the folders a command reads and writes, and a user's files among them) and the checks every case must pass.

A case runs ``saucepan.cli.main(argv)`` in-process (hundreds of cases a minute) with the working folder in its
world, and must end with exit 0, or exit 2 and one line on stderr; never a traceback, never 70 (a bug of ours),
never a hang (SIGALRM after :data:`CASE_LIMIT_S`), and the user's files (sentinels) untouched.
``SAUCEPAN_FUZZ_SURVEY=1`` records the failures instead of raising them, and prints them grouped at the end of the
run: the survey of a code base (all its failures at once, not only the first). ``SAUCEPAN_FUZZ_SCALE`` multiplies
the examples (0.1 for a quick look)."""

from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import os
import shutil
import signal
import sys
import tempfile
import time
import warnings
from collections import Counter, defaultdict
from pathlib import Path

from hypothesis import strategies as st

#: A case's time bound [s]: the issue's 30 s for bad input (and Hypothesis's deadline, below it, reports slow ones).
CASE_LIMIT_S = 30.0
#: Hypothesis's deadline for one example [ms] (none in a survey, which records slow cases by CASE_LIMIT_S instead).
DEADLINE_MS = 20_000 if os.environ.get("SAUCEPAN_FUZZ_SURVEY") != "1" else None
#: The memory bound of the issue [bytes].
MEMORY_LIMIT = 4 << 30
#: A case's data segment is limited to this [bytes] while it runs (RLIMIT_DATA, reset after): a safety net for a
#: shared machine, twice the bound; the bound itself is checked on the peak resident memory (a case that runs
#: over it is reported by name).
DATA_LIMIT = 2 * MEMORY_LIMIT

SURVEY = os.environ.get("SAUCEPAN_FUZZ_SURVEY") == "1"
#: Examples run, per entry point.
COUNTS: Counter = Counter()
#: With SURVEY, the failures: {entry point: [(reason, argv, stderr tail), ...]}.
FAILURES: dict = defaultdict(list)


# --- odd values ---------------------------------------------------------------------------------------------------

#: Numbers as a user types them, well and badly.
ODD_NUMBERS = ["0", "-1", "1", "2", "3", "1e308", "-1e308", "1e309", "nan", "NaN", "inf", "-inf", "1e20",
               "99999999999999999999", "-99999999999999999999", "0x10", "1.5", "", " ", "1_000", "\u00b3", "\u0661",
               "2**10", "1e-308", "-0", "4096", "1025", "20000", "100001", "10" * 20]
#: Strings: empty, 301 characters, control characters, a newline, shell and format specials, non-ASCII.
ODD_STRINGS = ["", "x" * 301, " ", "a\tb", "{}", "%s%n", "{0}", "${HOME}", "--", "-", "=", "é\u2603", "\u202e",
               "a\nb", "'", '"', "\\", "..", ".", "/", "__import__('os').system('false')"]
#: JSON values a clumsy or hostile hand might put anywhere in a file of ours.
ODD_JSON = [None, True, False, 0, -1, 1, 2, 0.5, -0.002, 1e300, -1e300, 1e-300, 10 ** 30, -(10 ** 30), "", "x",
            "x" * 301, "1:2", "Ho", "sticky", "box", "done", "running", [], [0], [0, 0, 0], [1e300, 0, 0],
            ["a", "b", "c"], [[1, 2]], {}, {"Ho": 1}, {"a": {"b": []}}, float("inf"), float("-inf"), float("nan")]
#: Nesting for the depth checks: 10,000 levels (Python's json gives up at about 1,000; a reader must say so).
DEEP_LEVELS = 10_000


def mostly(good, odd):
    """A value from @a good two times in three, else from @a odd: most arguments of a case valid, so that the
    odd one reaches the code past the first check."""
    return st.one_of(st.sampled_from(list(good)), st.sampled_from(list(good)), st.sampled_from(list(odd)))


@st.composite
def slots(draw, table, most_odd=2):
    """A case's arguments from @a table, {name: (good strategy, odd strategy)}: at most @a most_odd of them odd,
    the others good (a strategy may give None: the argument left out). Each odd value then meets code that the
    good ones let it reach: many odd values at once stop at the first check."""
    odd = draw(st.sets(st.sampled_from(sorted(table)), max_size=most_odd))
    return {k: draw(bad if k in odd else good) for k, (good, bad) in table.items()}


def odd_number():
    return st.sampled_from(ODD_NUMBERS)


def odd_string():
    return st.sampled_from(ODD_STRINGS)


def vector_text():
    """X,Y,Z as a user types it."""
    good = st.tuples(*[st.sampled_from(["0", "1", "-1", "0.01", "0.5"])] * 3).map(",".join)
    return st.one_of(good, st.sampled_from(["0,0,0", "1e308,0,0", "nan,0,0", "inf,1,0", "1,2", "1,2,3,4", "", "x,y,z",
                                            "1e20,1e20,1e20", "1;2;3", " 1 , 0 , 0 ", "-1e308,-1e308,1e308",
                                            "1e-320,0,0", "0,0,1e-300"]))


def frames_text():
    """A:B (and lists) as a user types them."""
    return st.one_of(st.sampled_from(["1:2", "1", "2", "2:1", "0:1", "1:1", "-1:2", "1:99999999999", "1:1e3", ":", "",
                                      "a:b", "1:2:3", "nan:1", "1,2", "1,50,100:110", "2,2", "99999999999999999999",
                                      "-99999999999999999999:1", "1:100001", "1-2", " 1 : 2 "]),
                     st.tuples(st.integers(-3, 5), st.integers(-3, 5)).map(lambda t: f"{t[0]}:{t[1]}"))


# --- damaged files ------------------------------------------------------------------------------------------------


def paths(node, prefix=()):
    """Every (path, value) in a JSON tree, containers included."""
    yield prefix, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from paths(v, prefix + (i,))


_DEEP = "__saucepan_fuzz_deep__"


def _deep_text(levels: int, kind: str) -> str:
    return ("[" * levels + "]" * levels) if kind == "list" else ('{"a":' * levels + "1" + "}" * levels)


def json_bytes(d) -> bytes:
    """@a d as JSON text; a value :data:`_DEEP` + kind becomes 10,000 levels of nesting there."""
    text = json.dumps(d, allow_nan=True)
    for kind in ("list", "dict"):
        text = text.replace(json.dumps(_DEEP + kind), _deep_text(DEEP_LEVELS, kind))
        text = text.replace(json.dumps(_DEEP + kind + "950"), _deep_text(950, kind))
    return text.encode()


@st.composite
def mutated(draw, base, max_edits=3):
    """@a base (a JSON tree) with 1 to @a max_edits edits at random paths: a value replaced by an odd one, by deep
    nesting or by another type, a key removed, an unknown key added."""
    d = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, max_edits))):
        spots = [p for p, _ in paths(d) if p]
        if not spots:
            break
        p = draw(st.sampled_from(spots))
        parent = d
        for k in p[:-1]:
            parent = parent[k]
        op = draw(st.sampled_from(["replace", "replace", "replace", "remove", "add", "deep"]))
        if op == "replace":
            parent[p[-1]] = copy.deepcopy(draw(st.sampled_from(ODD_JSON)))
        elif op == "deep":
            parent[p[-1]] = _DEEP + draw(st.sampled_from(["list", "dict", "list950", "dict950"]))
        elif op == "remove" and isinstance(parent, dict):
            del parent[p[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["colour", "extra", "fps", "Shape", "status"]))] = copy.deepcopy(
                draw(st.sampled_from(ODD_JSON)))
    return d


def corrupted_bytes(raw: bytes):
    """@a raw truncated, with a byte flipped, emptied, or replaced by random bytes."""
    n = max(len(raw), 1)
    return st.one_of(
        st.integers(0, n - 1).map(lambda i: raw[:i]),
        st.tuples(st.integers(0, n - 1), st.integers(0, 255)).map(
            lambda t: raw[:t[0]] + bytes([t[1]]) + raw[t[0] + 1:]),
        st.just(b""),
        st.binary(min_size=1, max_size=400),
        st.integers(0, n - 1).map(lambda i: raw[:i] + b"\x00" * 64 + raw[i:]),
    )


@st.composite
def reshaped(draw, base, keys):
    """@a base with one of @a keys (a top-level key, or "list[0].key" into a list of objects) set to a value of
    another type or shape: what a hand-edited record holds."""
    d = copy.deepcopy(base)
    key = draw(st.sampled_from(list(keys)))
    value = copy.deepcopy(draw(st.sampled_from(ODD_JSON + [[1], [None], [{"name": 3, "bake": 5}], [[]], {"0": 1},
                                                           _DEEP + "list950", _DEEP + "list"])))
    if "[0]." in key:
        lst, sub = key.split("[0].")
        items = d.get(lst)
        if isinstance(items, list) and items and isinstance(items[0], dict):
            items[0][sub] = value
        else:
            d[lst] = [{sub: value}]
    else:
        d[key] = value
    return d


def damaged_json(base: dict, keys=()):
    """Damaged versions of the JSON record or file @a base, as bytes: edited at random paths (wrong types, odd
    values, 10,000 levels deep), truncated or flipped, another top-level type, nested 10,000 levels as a whole, or
    a number too large for a float."""
    raw = json_bytes(base)
    whole = [b"[]", b"null", b'"x"', b"1", b"[" * DEEP_LEVELS + b"]" * DEEP_LEVELS,
             b'{"a":' * DEEP_LEVELS + b"1" + b"}" * DEEP_LEVELS, b"1" + b"0" * 400, b"NaN", b"{}",
             raw.replace(b"}", b', "format": "' + b"x" * 301 + b'"}', 1), raw + b"\n{}", b"\xef\xbb\xbf" + raw,
             raw.replace(b"1", b"1" + b"0" * 400, 1), raw.replace(b"0.", b"1e400*", 1)]
    shapes = [reshaped(base, keys or list(base)).map(json_bytes)] * 2
    return st.one_of(mutated(base).map(json_bytes), *shapes, corrupted_bytes(raw), st.sampled_from(whole))


# --- a world per example ------------------------------------------------------------------------------------------


def snapshot(root: Path) -> dict:
    """Every file, folder and symlink under @a root: {relative path: ("file", sha256) | ("dir",) | ("link", target)}."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = str(p.relative_to(root))
            if p.is_symlink():
                out[rel] = ("link", os.readlink(p))
            elif p.is_dir():
                out[rel] = ("dir",)
            elif p.is_file():
                try:
                    out[rel] = ("file", hashlib.sha256(p.read_bytes()).hexdigest())
                except OSError as e:
                    out[rel] = ("unreadable", str(e))
    return out


class Hang(BaseException):
    """Raised in the main thread by SIGALRM when a case outlives :data:`CASE_LIMIT_S`."""


@contextlib.contextmanager
def time_bound(seconds: float):
    def on_alarm(signum, frame):
        raise Hang(f"still running after {seconds:.0f} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@contextlib.contextmanager
def data_limit(nbytes: int):
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_DATA)
    cap = nbytes if hard == resource.RLIM_INFINITY else min(nbytes, hard)
    resource.setrlimit(resource.RLIMIT_DATA, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_DATA, (soft, hard))


class Result:
    def __init__(self, argv, rc, out, err, seconds, where, peak=(0, 0)):
        self.argv, self.rc, self.out, self.err, self.seconds, self.where = argv, rc, out, err, seconds, where
        self.peak = peak  # the process's peak resident memory before and after [bytes]

    def __repr__(self):
        return f"rc={self.rc} after {self.seconds:.1f} s, stderr={self.err[-600:]!r}"


def call(argv, cwd: Path, capfd, stop_at=()) -> Result:
    """``saucepan.cli.main(argv)`` in @a cwd, its stdout and stderr captured (Python's and the file descriptors'),
    fds 0-2 restored after (a command given --progress-json 1 may close one), warnings shown as the command line
    shows them (pytest makes them errors), SIGALRM after CASE_LIMIT_S. An exception in @a stop_at (a stand-in
    for Dask's cluster, raised where a valid run would start bakes) ends the case as rc "stopped here"."""
    from saucepan import cli

    argv = [str(a) for a in argv]
    saved = [os.dup(fd) for fd in (0, 1, 2)]
    here = os.getcwd()
    os.chdir(cwd)
    t0 = time.monotonic()
    peak0 = peak_rss()
    rc: object
    try:
        with warnings.catch_warnings():
            warnings.resetwarnings()
            for w in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
                warnings.simplefilter("ignore", w)
            with time_bound(CASE_LIMIT_S), data_limit(DATA_LIMIT):
                try:
                    rc = cli.main(argv)
                except SystemExit as e:  # argparse's own exits, if a parser lets one through
                    rc = e.code if isinstance(e.code, int) else (0 if e.code is None else f"SystemExit({e.code!r})")
                except stop_at as e:
                    rc = f"stopped here: {e}"
                except Hang as e:
                    rc = f"hang: {e}"
                except BaseException as e:  # noqa: BLE001 - anything escaping main is a finding
                    import traceback

                    rc = f"escaped main: {type(e).__name__}: {e}"
                    sys.stderr.write(traceback.format_exc())
    finally:
        seconds = time.monotonic() - t0
        os.chdir(here)
        for fd, s in zip((0, 1, 2), saved):
            os.dup2(s, fd)
            os.close(s)
    out, err = capfd.readouterr()
    return Result(argv, rc, out, err, seconds, cwd, (peak0, peak_rss()))


def peak_rss() -> int:
    """The process's peak resident memory [bytes] (Linux reports KiB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def problems(r: Result) -> list[str]:
    """What is wrong with the result @a r by the contract of every command: exit 0, or 2 with one line."""
    found = []
    if "Traceback (most recent call last)" in r.err or "Traceback (most recent call last)" in r.out:
        found.append("a traceback")
    if r.rc == 70:
        found.append("exit 70 (internal error): " + _last_line(r.err))
    elif isinstance(r.rc, str) and r.rc.startswith("hang"):
        found.append(f"a hang ({r.rc})")
    elif isinstance(r.rc, str) and not r.rc.startswith("stopped here"):
        found.append(r.rc)
    elif r.rc not in (0, 2) and not isinstance(r.rc, str):
        found.append(f"exit {r.rc}: " + _last_line(r.err))
    if r.rc == 2:
        lines = [ln for ln in r.err.splitlines() if ln.strip()]
        if len(lines) != 1:
            found.append(f"exit 2 with {len(lines)} lines on stderr, not one")
        elif not lines[0].startswith("saucepan: error: "):
            found.append("exit 2 whose line is not 'saucepan: error: ...'")
    if r.peak[1] > MEMORY_LIMIT >= r.peak[0]:
        found.append(f"peak memory {r.peak[1] / 2 ** 30:.1f} GB, over 4 GB")
    if r.seconds > CASE_LIMIT_S:
        found.append(f"took {r.seconds:.1f} s")
    return found


def _last_line(text: str) -> str:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    return lines[-1][:300] if lines else ""


def changed(before: dict, after: dict, under=()) -> list[str]:
    """The entries of @a before that @a after lost or changed (those under a path of @a under aside)."""
    out = []
    for rel, what in before.items():
        if any(rel == u or rel.startswith(u.rstrip("/") + "/") for u in under):
            continue
        now = after.get(rel)
        if now != what:
            out.append(f"{rel} {'deleted' if now is None else 'changed'}")
    return out


def report(entry: str, r: Result, found: list[str]) -> None:
    """Fail the example (or, in a survey, record it) with what was found."""
    COUNTS[entry] += 1
    if not found:
        return
    if SURVEY:
        FAILURES[entry].append((found, r.argv, _last_line(r.err), r.rc))
        return
    raise AssertionError(f"{entry}: {'; '.join(found)}\n  argv: {r.argv}\n  {r!r}")


def print_survey(stream=sys.stdout) -> None:
    """The survey's failures, per entry point and kind, with an example of each."""
    kinds = defaultdict(list)
    for entry, items in FAILURES.items():
        for found, argv, last, rc in items:
            for f in found:
                key = (entry, f.split(":")[0][:80] if not f.startswith("exit 70") else "exit 70: " +
                       f.split(": ", 2)[-1][:120])
                kinds[key].append((argv, last, rc))
    print(f"\n=== fuzz survey: {sum(len(v) for v in FAILURES.values())} failing examples of "
          f"{sum(COUNTS.values())} ===", file=stream)
    for (entry, kind), items in sorted(kinds.items()):
        argv, last, rc = items[0]
        shown = " ".join(repr(a) if " " in a or "\n" in a or not a else a for a in argv)[:400]
        print(f"[{entry}] {kind} x{len(items)}\n    e.g. saucepan {shown}\n    -> rc={rc} {last[:300]}", file=stream)


def fresh(parent: Path) -> Path:
    return Path(tempfile.mkdtemp(prefix="case-", dir=parent))


def remove(world: Path) -> None:
    shutil.rmtree(world, ignore_errors=True)


def examples(n: int) -> int:
    """@a n examples, times SAUCEPAN_FUZZ_SCALE (default 1; a quick look at 0.05)."""
    return max(1, round(n * float(os.environ.get("SAUCEPAN_FUZZ_SCALE", "1"))))
