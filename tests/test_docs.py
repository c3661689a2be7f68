"""Docs that cannot go stale: every measured table in docs/ names the command and the git
commit that made it; the install hints agree."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the provenance line bench/docs.py writes (and docs/benchmarks.md carries by hand)
PROVENANCE = re.compile(r"Made by `(?P<command>python [^`]+)` at commit "
                        r"(?P<commit>[0-9a-f]{7,40})")
REFERENCE = "<!-- not measured: a reference table -->"


def _tables(text: str):
    """(line number, header) of every markdown table: a '|' row followed by a '|---' row."""
    lines = text.splitlines()
    for i in range(len(lines) - 1):
        if lines[i].startswith("|") and re.match(r"^\|\s*:?-{3,}", lines[i + 1]) and \
                (i == 0 or not lines[i - 1].startswith("|")):
            yield i, lines[i]


def _is_commit(commit: str) -> bool | None:
    """Whether ``commit`` names a commit of this repository (None: no git checkout here)."""
    try:
        r = subprocess.run(["git", "cat-file", "-e", f"{commit}^{{commit}}"], cwd=ROOT,
                           capture_output=True, check=False)
    except OSError:
        return None
    if not (ROOT / ".git").exists():
        return None
    return r.returncode == 0


def test_every_measured_table_names_its_command_and_commit():
    found = 0
    for path in sorted((ROOT / "docs").glob("*.md")):
        lines = path.read_text().splitlines()
        for i, header in _tables(path.read_text()):
            if i > 0 and lines[i - 1].strip() == REFERENCE:
                continue
            found += 1
            # the provenance line: after the table inside a bench/docs.py block, or
            # (docs/benchmarks.md, written by hand from one run) anywhere before it
            block_end = next((k for k in range(i, len(lines))
                              if lines[k].startswith("<!-- docs.py:end")), None)
            after = lines[i:block_end] if block_end is not None else []
            before = lines[:i] if path.name == "benchmarks.md" else []
            hits = [m for m in map(PROVENANCE.search, after + before) if m]
            assert hits, f"{path.name}:{i + 1}: table {header[:50]!r} names no command/commit"
            m = hits[0]
            assert m["command"].startswith(("python bench/docs.py", "python -m paperpbd bench"))
            assert _is_commit(m["commit"]) in (True, None), f"{path.name}: {m['commit']}"
    assert found >= 4  # shaping's two, playback speed, and benchmarks.md's


def test_generated_blocks_are_well_formed():
    """Every begin marker has its end, each block once, and bench/docs.py knows its name."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_script", ROOT / "bench" / "docs.py")
    docs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(docs)
    assert docs.PROVENANCE.pattern == PROVENANCE.pattern
    names = []
    for path in (ROOT / "docs").glob("*.md"):
        text = path.read_text()
        begins = re.findall(r"<!-- docs.py:begin (\S+) -->", text)
        ends = re.findall(r"<!-- docs.py:end (\S+) -->", text)
        assert begins == ends, path.name
        names += begins
    assert sorted(names) == sorted(["shaping-scenes", "shaping-timings", "strain-map",
                                    "pictures", "playback-speed", "quick-run", "meshes",
                                    "pieces", "sessions", "large-solve", "large-shape",
                                    "large-drag"])
    assert len(set(names)) == len(names)


def test_pypbd_install_hint_is_the_same_in_readme_and_bench():
    from bench.methods import PYPBD_INSTALL

    assert PYPBD_INSTALL in (ROOT / "README.md").read_text()
    assert PYPBD_INSTALL in (ROOT / "docs" / "benchmarks.md").read_text()
