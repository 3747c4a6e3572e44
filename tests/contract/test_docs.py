"""The repository explains itself: every link in README.md and docs/ resolves, every
``docs/<page>.md#<anchor>`` cited by code, configs and tests exists, nothing points outside the
repository, the README stays a five-minute read and the package's layout shows its roles."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = sorted((ROOT / "docs").glob("*.md"))
PAGES = [ROOT / "README.md", *DOCS]
SKIP = {".git", "build", "dist", "outputs", "multirun", ".pytest_cache", ".hypothesis", "__pycache__"}
TEXT = {".py", ".md", ".yaml", ".yml", ".toml", ".ipynb", ".txt", ".cfg", ""}
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
CITE = re.compile(r"docs/(\w+\.md)#([\w-]+)")


def repo_files():
    for p in ROOT.rglob("*"):
        if p.is_file() and not SKIP.intersection(p.relative_to(ROOT).parts) and p.suffix in TEXT:
            if ".egg-info" not in str(p):
                yield p


def anchors(page: Path) -> set[str]:
    """The explicit ``<a id="...">`` anchors of a page and GitHub's slugs of its headings."""
    text = page.read_text()
    ids = set(re.findall(r'<a id="([^"]+)"></a>', text))
    for h in re.findall(r"^#+ (.+)$", re.sub(r"```.*?```", "", text, flags=re.S), flags=re.M):
        ids.add(re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-"))
    return ids


def test_nothing_points_outside_the_repository():
    outside = re.compile(r"MODEL\.md|DESIGN\.md|\.\./shared")
    hits = [
        f"{p.relative_to(ROOT)}:{n}"
        for p in repo_files()
        if p.name != "test_docs.py"
        for n, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
        if outside.search(line)
    ]
    assert not hits, hits


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_resolves(page):
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    bad = []
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue
        path, _, frag = target.partition("#")
        dest = page if not path else (page.parent / path).resolve()
        if not dest.exists():
            bad.append(f"{target}: no such file")
        elif frag and dest.suffix == ".md" and frag not in anchors(dest):
            bad.append(f"{target}: no anchor {frag!r} in {dest.name}")
    assert not bad, bad


def test_every_cited_anchor_exists():
    pages = {p.name: anchors(p) for p in DOCS}
    bad = [
        f"{p.relative_to(ROOT)}: docs/{name}#{frag}"
        for p in repo_files()
        if p.suffix != ".md"
        for name, frag in CITE.findall(p.read_text(errors="replace"))
        if frag not in pages.get(name, set())
    ]
    assert not bad, bad
    assert sum(1 for p in repo_files() for _ in CITE.finditer(p.read_text(errors="replace"))) > 30


def test_readme_is_a_five_minute_read():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 250


def test_package_top_level_holds_only_the_public_api():
    modules = sorted(p.name for p in (ROOT / "steamlab").glob("*.py"))
    assert set(modules) <= {"__init__.py", "api.py", "__main__.py"}, modules
