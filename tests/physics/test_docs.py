# SPDX-License-Identifier: GPL-3.0-or-later
"""The docs keep up with the code: the README's layout names every module and operator, every
``:cite:`` key resolves to docs/references.md, and nothing points to documents outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
TEXT_SUFFIXES = {".py", ".md", ".csv", ".toml", ".txt"}
SOURCES = [
    p
    for folder in ("physics", "aurora_addon", "operators", "tools", "scripts", "bench", "docs", "tests", "presets")
    for p in sorted((REPO / folder).rglob("*"))
    if p.suffix in TEXT_SUFFIXES and p.is_file()
]
SOURCES += [REPO / "README.md", REPO / "__init__.py"]


def _layout() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    return text.split("## Layout", 1)[1].split("```", 2)[1]


def test_readme_layout_names_every_module_and_operator():
    layout = _layout()
    modules = [
        p
        for folder in ("physics", "aurora_addon", "operators")
        for p in sorted((REPO / folder).glob("*.py"))
        if p.stem == "__main__" or not p.stem.startswith("_")
    ]  # private helpers need no entry
    missing = [
        p.relative_to(REPO).as_posix()
        for p in modules
        if not re.search(rf"\b{re.escape(p.stem if p.stem != '__main__' else '__main__')}\b", layout)
    ]
    operators = sorted(
        set(
            re.findall(
                r'bl_idname = "(aurora\.[a-z_]+)"',
                "".join(p.read_text(encoding="utf-8") for p in (REPO / "operators").glob("*.py")),
            )
        )
    )
    assert operators, "no operators found: the bl_idname pattern is stale"
    missing += [op for op in operators if op not in layout]
    assert not missing, f"README.md's Layout section does not name: {missing}"


def _entries() -> set[str]:
    text = (REPO / "docs" / "references.md").read_text(encoding="utf-8")
    return set(re.findall(r'^- <a id="([^"]+)"></a>\*\*\1\*\*: \S', text, flags=re.M))


def test_every_cite_key_resolves_to_one_reference():
    known = _entries()
    assert len(known) > 40  # every entry parsed: `- <a id="Key"></a>**Key**: text`, one per line
    missing: dict[str, str] = {}
    for path in SOURCES:
        if path == Path(__file__).resolve():
            continue
        for key in re.findall(r":cite:`([^`]+)`", path.read_text(encoding="utf-8", errors="replace")):
            if key not in known:
                missing.setdefault(key, path.relative_to(REPO).as_posix())
    assert not missing, f":cite: keys without an entry in docs/references.md: {missing}"


def test_no_pointer_to_documents_outside_the_repository():
    # The project's research notes (physics, scene, ecosystem, peers, style) are not shipped:
    # code and docs cite the sources themselves (docs/references.md).
    pattern = re.compile(r"shared/reference|\.\./shared|\b(physics|scene|ecosystem|peers|style)\.md\b")
    offenders = {
        p.relative_to(REPO).as_posix(): m.group(0)
        for p in SOURCES
        if p != Path(__file__).resolve()
        for m in [pattern.search(p.read_text(encoding="utf-8", errors="replace"))]
        if m
    }
    assert not offenders, f"pointers to documents outside the repository: {offenders}"
