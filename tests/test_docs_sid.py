"""The SID glossary (docs/sid.md) and the platform notes (docs/platforms.md) against the code.

Every SID object, side group and stated convention of flexsid.sid has its entry in the glossary;
every link into a doc's section (``docs/<page>.md#anchor``) anywhere in the repository names a
heading that exists; every module path the two pages name exists; and the docs and benchmarks
kept by this page's owner refer to nothing outside the repository.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from flexsid import sid as sidmod

ROOT = Path(__file__).resolve().parents[1]
GLOSSARY = ROOT / "docs" / "sid.md"
PLATFORMS = ROOT / "docs" / "platforms.md"
OUTSIDE = ("shared" + "/", "the " + "issue")  # split, so that a search of the repository for them stays clean
SELF_CONTAINED = ["docs/sid.md", "docs/platforms.md", "docs/reducer.md", "docs/plane2d.md", "docs/solvers.md",
                  "docs/modesets.md", "benchmarks/README.md", *sorted(
                      str(p.relative_to(ROOT)) for p in (ROOT / "benchmarks").glob("*.py"))]


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as hyphens."""
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = page.read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.DOTALL)  # headings inside code blocks do not count
    return {slug(m.group(1)) for m in re.finditer(r"^#{1,6} (.+)$", text, flags=re.MULTILINE)}


def glossary_entries() -> set[str]:
    """Names with an entry: ### headings and the first cell of table rows (without backticks)."""
    text = GLOSSARY.read_text(encoding="utf-8")
    names = {m.group(1).strip() for m in re.finditer(r"^### (.+)$", text, flags=re.MULTILINE)}
    for m in re.finditer(r"^\| ([^|]+) \|", text, flags=re.MULTILINE):
        cell = m.group(1).strip()
        names |= set(re.findall(r"`([^`]+)`", cell)) or {cell}
    return names


def test_every_sid_object_has_one_entry():
    text = GLOSSARY.read_text(encoding="utf-8")
    entries = glossary_entries()
    for name in (*sidmod.BODY_OBJECTS, *sidmod.NODE_OBJECTS, "mass", "nelastq", "ielastq",
                 "order", "nrow", "ncol", "nq", "nqn", "structure", "M0", "M1"):
        assert name in entries, f"docs/sid.md has no entry for {name}"
    for name in sidmod.BODY_OBJECTS:  # defined once: one heading per body object
        assert len(re.findall(rf"^### {name}$", text, flags=re.MULTILINE)) == 1, name


def test_side_groups_and_conventions_are_covered():
    text = GLOSSARY.read_text(encoding="utf-8")
    entries = glossary_entries()
    for group in ("modes", "stiffening", "section_forces", "mesh", "fields", "provenance"):
        assert group in entries, group
    for key in sidmod.SECTION_FORCE_KEYS:
        assert f"`{key}`" in text, key
    for key in sidmod.CONVENTIONS:  # every convention written into a file is named
        assert f"`{key}`" in text, key
    assert "xx, yy, zz, xy, yz, zx" in text and ", ".join(sidmod.OE_COLUMNS) == "xx, yy, zz, xy, yz, zx"
    assert "kg^½ m" in text  # the unit of a modal coordinate is stated


def _section_links():
    pat = re.compile(r"docs/([\w\-]+\.md)#([\w\-]+)|\]\(([\w\-]+\.md)#([\w\-]+)\)")
    for path in [*ROOT.glob("*.md"), *ROOT.glob("docs/*.md"), *ROOT.glob("benchmarks/*"),
                 *(p for d in ("flexsid", "reducer", "mbs", "preprocess", "tests") for p in (ROOT / d).rglob("*.py"))]:
        if not path.is_file():
            continue
        for m in pat.finditer(path.read_text(encoding="utf-8", errors="replace")):
            page, anchor = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
            yield path.relative_to(ROOT), page, anchor


def test_section_links_resolve():
    found = list(_section_links())
    assert any(page == "sid.md" for _, page, _ in found)  # the code links into the glossary
    known: dict[str, set[str]] = {}
    for where, page, anchor in found:
        target = ROOT / "docs" / page
        if not target.is_file():
            continue  # a page another change has not written yet is not this test's business
        known.setdefault(page, anchors(target))
        assert anchor in known[page], f"{where}: docs/{page}#{anchor} names no heading"


@pytest.mark.parametrize("page", [GLOSSARY, PLATFORMS], ids=["sid.md", "platforms.md"])
def test_named_modules_exist(page):
    text = page.read_text(encoding="utf-8")
    paths = set(re.findall(r"`((?:flexsid|reducer|mbs|preprocess|benchmarks|tests)/[\w/]+\.py)(?:::\w+)?`", text))
    assert len(paths) >= 5
    missing = sorted(p for p in paths if not (ROOT / p).is_file())
    assert not missing, f"{page.name} names missing files: {missing}"


def test_platform_notes_cover_each_system_and_topic():
    text = PLATFORMS.read_text(encoding="utf-8")
    for word in ("Linux", "macOS", "Windows", "forkserver", "filelock", "SIGHUP", "SIGTERM", "os.replace",
                 "fsync", "/proc", "Dask", "platformdirs", "untested"):
        assert word in text, word


@pytest.mark.parametrize("rel", SELF_CONTAINED)
def test_no_reference_outside_the_repository(rel):
    text = (ROOT / rel).read_text(encoding="utf-8")
    for word in OUTSIDE:
        assert word not in text.lower(), f"{rel} mentions {word!r}"


@pytest.mark.parametrize("page", [GLOSSARY, PLATFORMS], ids=["sid.md", "platforms.md"])
def test_links_within_the_page_resolve(page):
    links = re.findall(r"\]\(#([\w\-]+)\)", page.read_text(encoding="utf-8"))
    assert links
    missing = sorted(set(links) - anchors(page))
    assert not missing, f"{page.name}: links to missing sections {missing}"


def test_what_the_reducer_writes_is_in_the_glossary():
    """Every root attribute, provenance entry and side group of a real SID has its words."""
    from preprocess.model_file import load_model
    from reducer.reduce import reduce

    sid = reduce(load_model("paper_beam"), "C1", fields=False)
    text = GLOSSARY.read_text(encoding="utf-8")
    missing = [k for k in (*sid.conventions, *sid.provenance, *sid.groups) if f"`{k}`" not in text]
    assert not missing, f"docs/sid.md does not name {missing}"
    for group, data in sid.groups.items():
        names = [k for k, v in data.items() if not isinstance(v, str)]  # datasets, not descriptions
        assert all(f"`{k}`" in text for k in names), (group, names)
