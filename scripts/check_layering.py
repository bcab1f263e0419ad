#!/usr/bin/env python3
"""The engine's layering, as docs/architecture.md writes it down, checked on every include.

docs/architecture.md holds the one statement of the order: the table "The layers" (a rank and a
folder a row) and the table "Public headers" (each header of cpp/include/pdcal and the folder
whose concept it declares). A file may include its own folder and the folders of a lower rank;
an include of the same rank in another folder, or of a higher rank, runs upward (or sideways)
and is reported with its file and line.

    python3 scripts/check_layering.py            # the violations, exit 1 if any
    python3 scripts/check_layering.py --counts   # each folder's lines, as the doc's table shows
    python3 scripts/check_layering.py --write-doc  # and that table written into the doc
"""
from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "architecture.md"
SOURCE_SUFFIXES = (".cpp", ".hpp", ".c", ".h")
INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"')


@dataclass(frozen=True)
class Violation:
    path: str
    line: int
    include: str
    source_folder: str
    target_folder: str

    def __str__(self) -> str:
        return (f"{self.path}:{self.line}: {self.source_folder} includes {self.target_folder} "
                f"(\"{self.include}\"), against the layering of docs/architecture.md")


def _table_after(text: str, heading: str) -> list[list[str]]:
    """The rows (cells stripped of spaces and backticks) of the first table under `heading`."""
    lines = text.splitlines()
    try:
        start = next(i for i, ln in enumerate(lines) if ln.strip().lstrip("#").strip() == heading)
    except StopIteration:
        raise SystemExit(f"{DOC}: no heading '{heading}'") from None
    rows: list[list[str]] = []
    for ln in lines[start + 1:]:
        if ln.startswith("#"):
            break
        if not ln.startswith("|"):
            if rows:
                break
            continue
        cells = [c.replace("`", "").strip() for c in ln.strip().strip("|").split("|")]
        if set("".join(cells)) <= set("-: "):
            continue
        rows.append(cells)
    return rows[1:]  # without the header row


def read_layers(doc: Path = DOC) -> tuple[dict[str, int], dict[str, str]]:
    """The folders' ranks and the public headers' folders, from the doc."""
    text = doc.read_text(encoding="utf-8")
    ranks: dict[str, int] = {}
    for row in _table_after(text, "The layers"):
        rank, folder = int(row[0]), row[1].rstrip("/")
        ranks[folder] = rank
    headers: dict[str, str] = {}
    for row in _table_after(text, "Public headers"):
        for name in re.split(r"[,\s]+", row[0]):
            if name:
                headers[name] = row[1].rstrip("/")
    return ranks, headers


def folder_of(rel: str, headers: dict[str, str]) -> str | None:
    """The layer folder of a repository path (cpp/model/x.cpp -> model), None if outside them."""
    parts = rel.split("/")
    if parts[0] == "bindings":
        return "bindings"
    if parts[0] != "cpp" or len(parts) < 3:
        return None
    if parts[1] == "include" and parts[2] == "pdcal":
        return headers.get(parts[-1], "?")
    return parts[1]


def _resolve(root: Path, source: Path, include: str) -> Path | None:
    """Where an include in quotes points, by the engine's include directories (None: outside)."""
    for base in (source.parent, root / "cpp" / "include", root / "cpp", root / "bindings",
                 root / "cpp" / "c" / "include"):
        candidate = base / include
        if candidate.is_file():
            return candidate.resolve()
    return None


def sources(root: Path = ROOT) -> list[Path]:
    files = [p for d in ("cpp", "bindings") for p in sorted((root / d).rglob("*"))
             if p.suffix in SOURCE_SUFFIXES and p.is_file()]
    return files


def check(ranks: dict[str, int], headers: dict[str, str],
          root: Path = ROOT) -> tuple[list[Violation], list[str]]:
    """Every upward or sideways include, and every problem with the tables themselves."""
    problems: list[str] = []
    public = sorted(p.name for p in (root / "cpp" / "include" / "pdcal").glob("*.hpp"))
    for name in public:
        if name not in headers:
            problems.append(f"cpp/include/pdcal/{name}: not in the table 'Public headers' of docs/architecture.md")
    for name, folder in sorted(headers.items()):
        if name not in public:
            problems.append(f"docs/architecture.md: 'Public headers' lists {name}, which does not exist")
        if folder not in ranks:
            problems.append(f"docs/architecture.md: {name} is given the folder {folder}, which has no rank")
    violations: list[Violation] = []
    for path in sources(root):
        rel = path.relative_to(root).as_posix()
        src = folder_of(rel, headers)
        if src is None:
            continue
        if src not in ranks:
            problems.append(f"{rel}: its folder {src} has no rank in docs/architecture.md")
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            target = _resolve(root, path, m.group(1))
            if target is None:
                continue
            dst = folder_of(target.relative_to(root.resolve()).as_posix(), headers)
            if dst is None or dst == src:
                continue
            if dst not in ranks or ranks[dst] >= ranks[src]:
                violations.append(Violation(rel, number, m.group(1), src, dst))
    return violations, problems


def line_counts(ranks: dict[str, int], headers: dict[str, str]) -> dict[str, int]:
    counts = {folder: 0 for folder in ranks}
    for path in sources():
        folder = folder_of(path.relative_to(ROOT).as_posix(), headers)
        if folder in counts:
            counts[folder] += len(path.read_text(encoding="utf-8", errors="replace").splitlines())
    return counts


def main(argv: list[str]) -> int:
    ranks, headers = read_layers()
    if "--counts" in argv or "--write-doc" in argv:
        counts = line_counts(ranks, headers)
        table = ["| rank | folder | lines |", "|---|---|---|"]
        table += [f"| {ranks[f]} | `{f}/` | {counts[f]:,} |" for f in sorted(ranks, key=lambda f: (ranks[f], f))]
        table.append(f"| | all | {sum(counts.values()):,} |")
        if "--write-doc" in argv:  # the table under the LINE-COUNTS marker of the doc, anew
            lines = DOC.read_text(encoding="utf-8").splitlines()
            at = next(i for i, ln in enumerate(lines) if ln.startswith("<!-- LINE-COUNTS"))
            end = at + 1
            while end < len(lines) and lines[end].startswith("|"):
                end += 1
            DOC.write_text("\n".join(lines[:at + 1] + table + lines[end:]) + "\n", encoding="utf-8")
        print("\n".join(table))
        return 0
    violations, problems = check(ranks, headers)
    for item in [*problems, *map(str, violations)]:
        print(item)
    return 1 if violations or problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
