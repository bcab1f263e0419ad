#!/usr/bin/env python3
"""Renders docs/errors.md from tests/data/errors_catalog.json (the one list of bad inputs).

    python3 scripts/render_errors_doc.py          # writes docs/errors.md
    python3 scripts/render_errors_doc.py --check  # exit 1 when docs/errors.md is out of date
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CATALOG = ROOT / "tests" / "data" / "errors_catalog.json"
DOC = ROOT / "docs" / "errors.md"

HEAD = """# Bad inputs and their messages

Every bad input gets one line on stderr, `PROG: error: MESSAGE`, and exit status 2 from both
CLIs (`pdcal`, `pdcal_cpp`); nothing is written then. The Python API raises
`pdcal.PdcalError` (a `ValueError`) with the same message. An unexpected failure inside the
engine says `PROG: internal error: ...` in one line with exit status 3 (Python: `PdcalError`
whose message starts with `internal error:`), never a traceback; a library's exception that
a reader let through (a JSON type error, an allocation too large) is a bad input: exit 2.
The C API (`pdcal_c.h`) answers a bad mechanism or calibration file with `pdcal_create`
returning NULL and the message in its buffer.

This file is made from `tests/data/errors_catalog.json` by `scripts/render_errors_doc.py`;
`tests/python/test_errors_catalog.py` runs every entry through `pdcal`, `pdcal_cpp`, the
Python API and (for the file entries marked C) the C API, and checks this file is up to date.
In the messages, `{d}` is the directory of the files and `{prog}` the program's name.

| # | id | bad input | command (example) | message contains | exit | Python API (PdcalError; its message when it differs) | C API |
|---|---|---|---|---|---|---|---|
"""


def _cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def render() -> str:
    rows = []
    entries = json.loads(CATALOG.read_text())["entries"]
    for i, e in enumerate(entries, 1):
        cmd = " ".join(e["args"])
        py = f"`{e['python']}`" if e.get("python") else "(CLI only)"
        if e.get("python_message"):
            py += f": `{e['python_message']}`"
        c = f"`pdcal_create` NULL ({e['c']})" if e.get("c") else ""
        rows.append(f"| {i} | `{e['id']}` | {_cell(e['what'])} | `{_cell(cmd)}` | `{_cell(e['message'])}` | "
                    f"{e['exit']} | {_cell(py)} | {c} |")
    return HEAD + "\n".join(rows) + f"\n\n{len(entries)} kinds of bad input.\n"


def main() -> int:
    text = render()
    if "--check" in sys.argv[1:]:
        if DOC.read_text() != text:
            print("docs/errors.md is out of date: run scripts/render_errors_doc.py", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
