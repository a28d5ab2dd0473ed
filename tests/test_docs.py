"""The documentation: the generated scenario reference is current, the README is a short
front door that names every command, and every relative link resolves."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

import click
import pytest

from rings_payload.tools.docgen import REGENERATE, SCENARIO_DOC, scenario_reference

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
README_MAX_BYTES = 8192
PAPER_TITLE = "Radiometric Interferometry for Deep Space Navigation using Geostationary Satellites"

_FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)
_CODE_SPAN = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"!?\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def _prose(text: str) -> str:
    """Markdown without fenced code blocks and code spans (links there are not links)."""
    return _CODE_SPAN.sub("", _FENCE.sub("", text))


def _relative_links(path: Path) -> list[str]:
    targets = []
    for target in _LINK.findall(_prose(path.read_text(encoding="utf-8"))):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue  # http:, mailto:, an anchor in the same page
        targets.append(target)
    return targets


def test_scenario_reference_is_generated_from_the_field_table():
    doc = ROOT / SCENARIO_DOC
    assert doc.exists(), f"{SCENARIO_DOC} is missing; run `{REGENERATE}`"
    assert doc.read_text(encoding="utf-8") == scenario_reference(), (
        f"{SCENARIO_DOC} differs from the scenario field table "
        f"(rings_payload.scenario.FIELDS); run `{REGENERATE}`"
    )


def test_scenario_reference_lists_every_field():
    from rings_payload.scenario import FIELDS

    text = scenario_reference()
    for section, fields in FIELDS.items():
        name = section.removesuffix("[]")
        heading = f"`[[{name}]]`" if section.endswith("[]") else f"`[{name}]`"
        assert f"## {heading}\n" in text
        for f in fields:
            assert f"| `{f.key}` | {f.kind} |" in text, (section, f.key)


def test_readme_is_a_front_door():
    size = len(README.read_bytes())
    assert size <= README_MAX_BYTES, (
        f"README.md is {size} bytes; keep it at most {README_MAX_BYTES} and move detail "
        "into docs/"
    )


def test_readme_quickstart_and_citation():
    text = README.read_text(encoding="utf-8")
    for command in ("make demo", "make test"):
        assert re.search(rf"^{command}$", text, re.M), f"Quickstart lacks `{command}`"
    assert PAPER_TITLE in " ".join(text.split())
    for author in ("Moshe Golani", "Yoram Rozen", "Hector Rotstein"):
        assert author in text


def _command_rows() -> str:
    text = README.read_text(encoding="utf-8")
    return "\n".join(line for line in text.splitlines() if line.startswith("|"))


def test_readme_command_table_names_every_command():
    from rings_payload.cli import main

    rows = _command_rows()
    missing = []
    for name, cmd in sorted(main.commands.items()):
        if cmd.hidden:
            continue
        names = [name]
        if isinstance(cmd, click.Group):
            names = [f"{name} {sub}" for sub, c in sorted(cmd.commands.items()) if not c.hidden]
        for full in names:
            if not re.search(rf"`rings {re.escape(full)}(?![\w-])", rows):
                missing.append(f"rings {full}")
    assert not missing, f"README.md's command table lacks: {', '.join(missing)}"


@pytest.mark.parametrize("path", [README, *DOCS], ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(path):
    broken = []
    for target in _relative_links(path):
        file_part = unquote(target.split("#", 1)[0])
        if file_part and not (path.parent / file_part).exists():
            broken.append(target)
    assert not broken, f"{path.relative_to(ROOT)}: links to missing files: {', '.join(broken)}"


def test_docs_exist():
    names = {p.name for p in DOCS}
    expected = {"architecture.md", "validation.md", "paper.md", "performance.md", "faults.md",
                "budget.md", "clocks.md", "scenario.md"}
    assert expected <= names, f"docs/ lacks {sorted(expected - names)}"
