"""docs/api.rst documents every top-level name of ``parashock``, each on a page."""

import re

import pytest
from conftest import REPO

import parashock

API = REPO / "docs" / "api.rst"


def _directives(text, name):
    """``(options, entries)`` of every ``.. NAME::`` directive of ``text``."""
    found = []
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.strip() != f".. {name}::":
            continue
        options, entries = set(), []
        for body in lines[i + 1 :]:
            if body.strip() and not body.startswith(" "):
                break
            stripped = body.strip()
            if stripped.startswith(":"):
                options.add(stripped.split(":")[1])
            elif stripped:
                entries.append(stripped)
        found.append((options, entries))
    return found


@pytest.fixture(scope="module")
def top_level():
    """The names the top-level part of api.rst documents, in order."""
    text = API.read_text(encoding="utf-8")
    assert ".. currentmodule:: parashock\n" in text
    names = []
    for options, entries in _directives(text, "autosummary"):
        if "recursive" in options:  # the module pages
            continue
        assert "toctree" in options, f"a table without pages: {entries}"
        names += entries
    names += re.findall(r"^\.\. (?:py:)?(?:data|function|class):: (\w+)$", text, flags=re.M)
    return names


def test_every_top_level_name_is_documented(top_level):
    missing = sorted(set(parashock.__all__) - set(top_level))
    assert not missing, f"add to docs/api.rst: {missing}"


def test_no_stale_or_repeated_top_level_name(top_level):
    assert sorted(set(top_level) - set(parashock.__all__)) == []
    assert len(top_level) == len(set(top_level))


def test_module_pages_kept():
    text = API.read_text(encoding="utf-8")
    recursive = [e for o, e in _directives(text, "autosummary") if "recursive" in o]
    assert len(recursive) == 1 and {"io", "extraction", "forward"} <= set(recursive[0])
