"""The documentation renders on GitHub and stays true to the files it describes.

- every relative link and image in README.md and docs/*.md resolves to a file, and a ``#anchor`` to a heading of
  its page (GitHub's heading ids);
- the README's MemoryBench table (between its ``memorybench-table`` markers) is the table that
  ``python -m eval.memorybench`` wrote to results/memorybench_cpu.md, and its Colosseum table (between its
  ``colosseum-table`` markers) is the short form of results/colosseum_cpu.json;
- the README stays short;
- no line of the repository refers to its authors' work periods (pytest's fixture scope name aside).

Pure text checks: no simulator, no torch.
"""
from __future__ import annotations

import json

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
RESULTS_TABLE = ROOT / "results" / "memorybench_cpu.md"
TABLE_START, TABLE_END = "<!-- memorybench-table:start -->", "<!-- memorybench-table:end -->"
README_MAX_LINES = 220


def _pages() -> list[Path]:
    return [README, *sorted(DOCS.glob("*.md"))]


# ---------------------------------------------------------------------------------------------- links and anchors
FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.S | re.M)
INLINE_CODE = re.compile(r"`[^`\n]*`")
LINK = re.compile(r"!?\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.M)


def _prose(text: str) -> str:
    """The page without fenced code blocks and inline code spans, where brackets are not links."""
    return INLINE_CODE.sub("", FENCE.sub("", text))


def github_anchor(heading: str) -> str:
    """The id GitHub gives a heading: lower case, punctuation dropped (letters, digits, '_', '-' and spaces kept),
    spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """Every heading id of ``page``, repeated headings numbered as GitHub does (``x``, ``x-1``, ...)."""
    seen: dict[str, int] = {}
    ids = set()
    for heading in HEADING.findall(FENCE.sub("", page.read_text(encoding="utf-8"))):
        base = github_anchor(heading)
        n = seen.get(base, 0)
        ids.add(base if n == 0 else f"{base}-{n}")
        seen[base] = n + 1
    return ids


def links(page: Path) -> list[str]:
    return LINK.findall(_prose(page.read_text(encoding="utf-8")))


def test_the_documentation_pages_exist_and_the_readme_links_each():
    expected = {"tasks.md", "data.md", "model.md", "training.md", "evaluation.md", "results.md"}
    pages = {p.name for p in DOCS.glob("*.md")}
    assert expected <= pages, expected - pages
    linked = {Path(target.split("#")[0]).name for target in links(README) if target.startswith("docs/")}
    assert pages <= linked, f"docs pages the README does not link: {sorted(pages - linked)}"


def test_github_anchor_matches_githubs_rule():
    assert github_anchor("The closed-loop memory property") == "the-closed-loop-memory-property"
    assert github_anchor("`make demo`") == "make-demo"
    assert github_anchor("Result: MemoryBench at CPU scale") == "result-memorybench-at-cpu-scale"
    assert github_anchor("The random-pose baseline (`eval/baselines.py`)") == "the-random-pose-baseline-evalbaselinespy"


@pytest.mark.parametrize("page", _pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_and_image_resolves(page: Path):
    dead = []
    for target in links(page):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # https:, mailto:, ...
            continue
        path, _, anchor = target.partition("#")
        resolved = (page.parent / path).resolve() if path else page
        if not resolved.exists():
            dead.append(f"{target}: no file {resolved.relative_to(ROOT) if ROOT in resolved.parents else resolved}")
        elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
            dead.append(f"{target}: no heading #{anchor} in {resolved.relative_to(ROOT)}")
    assert not dead, f"{page.relative_to(ROOT)}: dead links:\n" + "\n".join(dead)


# ---------------------------------------------------------------------------------------------- README
def test_the_readme_table_is_the_published_one():
    """``eval.memorybench`` writes the table to results/memorybench_cpu.md (and, with ``readme=``, between the
    README's markers): the two must not drift apart."""
    lines = README.read_text(encoding="utf-8").splitlines()
    assert lines.count(TABLE_START) == 1 and lines.count(TABLE_END) == 1, "one pair of table markers"
    start, end = lines.index(TABLE_START), lines.index(TABLE_END)
    assert start < end
    readme_table = [line for line in lines[start + 1:end] if line.startswith("|")]
    published = [line for line in RESULTS_TABLE.read_text(encoding="utf-8").splitlines() if line.startswith("|")]
    assert readme_table, "no table between the README's markers"
    assert readme_table == published, "README table differs from results/memorybench_cpu.md: rerun eval.memorybench"
    from eval.memorybench_report import markdown
    from eval.memorybench_rows import read_table

    rendered = markdown(read_table(RESULTS_TABLE.with_suffix(".json"))).splitlines()
    # the "(stale)" marks depend on the checkout's git history (a shallow clone has none): the rest on the file alone
    assert [line.replace(" (stale) |", " |") for line in readme_table] == rendered, (
        "README table is not what eval.memorybench renders from results/memorybench_cpu.json: rerun it")


def test_the_readme_colosseum_table_is_the_published_result():
    """``eval.colosseum readme=`` writes ``readme_table`` of the result between the README's colosseum markers."""
    from eval.colosseum_result import README_MARKERS, readme_table

    text = README.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    found = [[i for i, line in enumerate(lines) if line.strip() == marker] for marker in README_MARKERS]
    assert [len(f) for f in found] == [1, 1] and found[0][0] < found[1][0], "one pair of colosseum-table markers"
    between = "".join(lines[found[0][0] + 1:found[1][0]])
    result = json.loads((ROOT / "results" / "colosseum_cpu.json").read_text(encoding="utf-8"))
    assert between == readme_table(result), (
        "README's Colosseum table is not results/colosseum_cpu.json's: rerun python -m eval.colosseum ... readme=")


def test_the_readme_is_short():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines; the detail belongs in docs/"


# ---------------------------------------------------------------------------------------------- work periods
WORD = "ses" + "sion"  # spelled in two halves so that this file does not match itself
# The word with a number, after "this", in the plural, or inside an identifier between underscores: no letter on
# either side of it.
WORK_PERIOD = re.compile(rf"(?<![a-z]){WORD}s?(?![a-z])", re.I)
# Technical uses of the word, removed from a line before it is checked (each listed, none by pattern alone):
TECHNICAL = [
    re.compile(rf"""scope\s*=\s*["']{WORD}["']"""),  # pytest's fixture scope
]
SCANNED_SUFFIXES = {".py", ".md", ".json", ".yaml", ".yml", ".toml", ".sh", ".txt", ".cfg"}
SKIPPED_DIRS = {".git", ".venv", "data", "runs", "logs", "build", "__pycache__", ".pytest_cache"}


def _repository_files() -> list[Path]:
    """Tracked files and new ones git does not ignore; without git, a walk that skips the ignored folders."""
    if shutil.which("git") and (ROOT / ".git").exists():
        out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT,
                             capture_output=True, check=True).stdout.decode()
        files = [ROOT / name for name in out.split("\0") if name]
    else:
        files = [p for p in ROOT.rglob("*") if p.is_file() and not (set(p.relative_to(ROOT).parts) & SKIPPED_DIRS)
                 and not any(part.endswith(".egg-info") for part in p.parts)]
    return sorted(p for p in set(files) if p.is_file() and (p.suffix in SCANNED_SUFFIXES or p.name == "Makefile"))


def test_no_line_refers_to_the_authors_work_periods():
    hits = []
    for path in _repository_files():
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), start=1):
            checked = line
            for technical in TECHNICAL:
                checked = technical.sub("", checked)
            if WORK_PERIOD.search(checked):
                hits.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:160]}")
    assert not hits, "lines about the authors' work periods (say what was found, with a date or a commit):\n" + (
        "\n".join(hits))
