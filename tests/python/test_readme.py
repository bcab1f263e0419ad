"""The README is a newcomer's page: short, its links and examples alive.

- at most 150 lines, the two commands first, as the Makefile defines them;
- every relative link of README.md and docs/*.md names a file that exists (and a heading of it
  when it has an anchor);
- the C++ example is, word for word, the part of tests/consumer/main.cpp that ctest builds
  against the installed library and runs (consumer_find_package);
- the five-step campaign, the hexapod's and the Python example run as written.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import BIN, ROOT

README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
MAX_LINES = 150

LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")


def code_blocks(text: str, lang: str) -> list[str]:
    """The fenced blocks of a language ("" for those without one), in order."""
    return [m.group(2) for m in re.finditer(r"^```(\w*)\n(.*?)^```$", text, re.S | re.M) if m.group(1) == lang]


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    s = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return s.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = re.sub(r"^```.*?^```$", "", path.read_text(), flags=re.S | re.M)
    return {slug(m.group(1)) for m in re.finditer(r"^#+ +(.+?) *$", text, re.M)}


def test_readme_is_at_most_150_lines() -> None:
    n = len(README.read_text().splitlines())
    assert n <= MAX_LINES, f"README.md has {n} lines (at most {MAX_LINES}): move reference material to docs/"


def test_readme_starts_with_the_two_commands_of_the_makefile() -> None:
    first = code_blocks(README.read_text(), "")[0].splitlines()
    assert [line.split()[:2] for line in first if line.startswith("make ")] == [["make", "demo"], ["make", "test"]]
    makefile = (ROOT / "Makefile").read_text()
    for target in ("demo", "test"):
        assert re.search(rf"^{target}:", makefile, re.M), f"the Makefile has no target {target}"


@pytest.mark.parametrize("doc", [README, *DOCS], ids=lambda p: str(Path(p).relative_to(ROOT)))
def test_relative_links_point_at_existing_files(doc: Path) -> None:
    text = re.sub(r"^```.*?^```$", "", doc.read_text(), flags=re.S | re.M)  # links in code are not links
    broken = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto: ...
            continue
        path, _, anchor = target.partition("#")
        dest = (doc.parent / path).resolve() if path else doc
        if not dest.exists():
            broken.append(f"{target} (no file {dest})")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target} (no heading #{anchor} in {dest.name})")
    assert not broken, f"{doc.name}: broken links: {broken}"


def test_readme_cpp_example_is_the_consumer_programs() -> None:
    blocks = code_blocks(README.read_text(), "cpp")
    assert len(blocks) == 1, "the README has one C++ example"
    main = (ROOT / "tests" / "consumer" / "main.cpp").read_text()
    m = re.search(r"^// README:begin[^\n]*\n(.*?)^// README:end$", main, re.S | re.M)
    assert m, "tests/consumer/main.cpp has no README:begin / README:end block"
    assert blocks[0] == m.group(1), "the README's C++ example differs from tests/consumer/main.cpp's README block"


def _env() -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"  # the pdcal of this interpreter
    return env


def test_readme_campaign_and_python_example_run_as_written(tmp_path: Path) -> None:
    """The five steps (the shell block), then the Python example on step 1's plan, in one
    directory: one plan of 30 over the whole grid, the test's cost."""
    blocks = code_blocks(README.read_text(), "sh")
    assert len(blocks) == 2, "the README has two shell examples: the campaign, then on the hexapod"
    for block in blocks:
        r = subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, env=_env(), capture_output=True,
                           text=True, timeout=900)
        assert r.returncode == 0, r.stdout + r.stderr
    for name in ("plan.csv", "plan.json", "meas.csv", "truth.json", "cal.json", "commands.csv", "report/report.html",
                 "hplan.csv", "hmeas.csv", "hcal.json", "hcommands.csv", "hreport/report.html"):
        assert (tmp_path / name).is_file(), f"the campaign wrote no {name}"
    commands = (tmp_path / "commands.csv").read_text().splitlines()
    assert len(commands) == 3 and "g1_mm" in commands[0]
    commands = (tmp_path / "hcommands.csv").read_text().splitlines()
    assert len(commands) == 2 and "leg6_mm" in commands[0]

    blocks = code_blocks(README.read_text(), "python")
    assert len(blocks) == 1, "the README has one Python example"
    r = subprocess.run([sys.executable, "-c", blocks[0]], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    predicted, verified = (float(v) for v in r.stdout.split()[-2:])
    assert 0 < predicted < 0.05 and 0 < verified < 0.05, r.stdout  # mm: the calibration's scale, not the 0.5 mm before
    assert (tmp_path / "cal-py.json").is_file()
