"""The repository stands alone: no tracked file names a path outside it (notes a user does not have, this machine's
folders), the docs' links and the names they cite exist, and docs/physics.md has the sections the code cites."""

import re
import subprocess
import unicodedata

import pytest

from tests.helpers import ROOT

# Built from pieces, so that this file does not match itself.
_MD = "." + "md"
OUTSIDE = [
    ".." + "/shared",                      # the notes folder beside the checkout
    "/" + "work/",                         # this machine's work tree: the checkout and the notes beside it
    "REFERENCE" + _MD, "TOOLCHAIN" + _MD, "STYLE" + _MD,  # notes that are not part of the repository
    "/" + "tmp/",                          # a scratch path: gone on the next machine
    "/" + "root/", "/" + "home/",          # someone's home folder
]

PHYSICS_SECTIONS = ["Kernel (uGIMP)", "APIC transfers", "Time step", "Return mapping",
                    "Calibration: rheometer to model", "Analytic flows", "Blending domain"]


def tracked_files():
    try:
        r = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, timeout=60)
    except OSError:
        pytest.skip("git is not available")
    if r.returncode != 0:
        pytest.skip("not a git checkout")
    return [ROOT / p for p in r.stdout.decode().split("\0") if p]


def text_of(path):
    try:
        data = path.read_bytes()
    except OSError:  # listed but deleted in the work tree
        return None
    if b"\0" in data[:8192]:
        return None
    return data.decode("utf-8", errors="replace")


def test_no_tracked_file_names_a_path_outside_the_repository():
    root = str(ROOT)
    hits = []
    for p in tracked_files():
        text = text_of(p)
        if text is None:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            for pat in OUTSIDE + [root]:
                if pat in line:
                    hits.append(f"{p.relative_to(ROOT)}:{n}: {pat!r}: {line.strip()[:100]}")
    assert not hits, "tracked files name paths outside the repository (cite docs/ or the literature):\n" + \
        "\n".join(hits)


def slug(heading):
    """GitHub's anchor of a Markdown heading."""
    s = heading.strip().lower()
    s = "".join(c for c in s if c in " -_" or unicodedata.category(c)[0] in "LN")
    return s.replace(" ", "-")


def headings(md):
    return [m.group(2).strip() for m in re.finditer(r"^(#{1,6})\s+(.+?)\s*#*\s*$", md, re.M)]


def markdown_files():
    return [p for p in tracked_files() if p.suffix == ".md" and p.exists()]


def test_physics_md_has_the_sections_the_code_cites():
    names = headings((ROOT / "docs" / "physics.md").read_text(encoding="utf-8"))
    for s in PHYSICS_SECTIONS:
        assert s in names, f"docs/physics.md lacks the section {s!r}"


def test_citations_of_physics_md_name_its_sections():
    """'docs/physics.md, Return mapping' (or 'physics.md section "Time step"') must name a section that exists, so a
    renamed section cannot leave stale citations behind; a section number is not a citation (the sections have none)."""
    names = [h.lower() for h in headings((ROOT / "docs" / "physics.md").read_text(encoding="utf-8"))]
    bad = []
    cite = re.compile(r"physics\.md(?:,|:|\s+section)?\s*[\"'“]?([^)\"'”\n;\]]{0,80})")
    for p in tracked_files():
        text = text_of(p)
        if text is None or p.suffix not in (".py", ".md", ".h", ".cpp", ".pyi", ".txt", ".json", ".toml"):
            continue
        for m in cite.finditer(text):
            c = m.group(1).strip()
            if not c or not c[0].isalnum():
                continue
            if c[0].isdigit():
                bad.append(f"{p.relative_to(ROOT)}: cites a section by number: {m.group(0)!r}")
                continue
            if not c[0].isupper():  # prose such as "physics.md is ...", not a section name
                continue
            c = c.lower()
            # the citation may run on into prose: 'Return mapping): ...', 'Time step and Analytic flows'
            heads = {c} | {c.split(sep)[0].strip() for sep in (":", ",", " (", " and ")}
            if not any(len(x) >= 4 and (x.startswith(h) or h.startswith(x)) for h in names for x in heads):
                bad.append(f"{p.relative_to(ROOT)}: no section of docs/physics.md is called {m.group(1).strip()!r}")
    assert not bad, "\n".join(bad)


def test_relative_links_in_the_docs_resolve():
    bad = []
    for md in markdown_files():
        text = md.read_text(encoding="utf-8")
        for m in re.finditer(r"\]\(([^)\s]+)\)", text):
            target = m.group(1)
            if re.match(r"^[a-z]+:", target):  # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            dest = (md.parent / path).resolve() if path else md
            if not dest.exists():
                bad.append(f"{md.relative_to(ROOT)}: link to a missing file: {target}")
                continue
            if anchor and dest.suffix == ".md":
                if anchor not in {slug(h) for h in headings(dest.read_text(encoding="utf-8"))}:
                    bad.append(f"{md.relative_to(ROOT)}: link to a missing section: {target}")
    assert not bad, "\n".join(bad)


def test_code_names_the_docs_cite_exist():
    """Backticked C++ names (`returnMap`, `Simulation::substep`, `kSigmaYFloor`), repository paths
    (`cpp/saucepan/mpm/ehb.h`) and file names (`kernel.h`) in the docs must exist in the code: a doc that names a
    function that was renamed or never written misleads the next reader."""
    files = [p for p in tracked_files() if p.exists()]
    basenames = {p.name for p in files}
    code = "\n".join(text_of(p) or "" for p in files if p.suffix in (".h", ".cpp", ".py", ".pyi"))
    bad = []
    for md in markdown_files():
        text = md.read_text(encoding="utf-8")
        for m in re.finditer(r"`([^`\n]+)`", text):
            tok = m.group(1)
            if re.fullmatch(r"(?:[A-Z]\w+::)?[a-z]+[A-Z]\w*|k[A-Z]\w+", tok):  # camelCase: C++ names
                name = tok.split("::")[-1]
                if not re.search(r"\b" + re.escape(name) + r"\b", code):
                    bad.append(f"{md.relative_to(ROOT)}: `{tok}` is not in the code")
            elif re.fullmatch(r"(?:cpp|python|tests|docs|addon|presets|benchmarks)/[\w./*-]+", tok):
                if not any(True for _ in ROOT.glob(tok.rstrip("/"))):
                    bad.append(f"{md.relative_to(ROOT)}: `{tok}` does not exist")
            elif re.fullmatch(r"\w+\.(?:h|cpp|py|pyi)", tok):
                if tok not in basenames:
                    bad.append(f"{md.relative_to(ROOT)}: no file is called `{tok}`")
    assert not bad, "\n".join(bad)
