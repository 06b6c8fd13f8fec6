"""What the README states about the published reports and the config is what they hold."""

from __future__ import annotations

import json
import re

from pipeline import PROJECT_ROOT

README = (PROJECT_ROOT / "README.md").read_text()
REPORTS = PROJECT_ROOT / "reports"


def _section(title: str) -> str:
    start = README.index(f"\n## {title}\n")
    return README[start:README.index("\n## ", start + 1)]


def test_the_quoted_fig13_table_is_the_published_one_whole():
    section = _section("The reproduced table")
    quoted = section[section.index("holds whole:\n\n") + len("holds whole:\n\n"):section.index("\n\nBeside chance")]
    assert quoted == (REPORTS / "fig13" / "table.md").read_text().rstrip("\n"), (
        "republished? copy reports/fig13/table.md into the README's 'The reproduced table'")


def test_each_report_is_said_to_be_published_at_the_commit_its_run_json_names():
    text = _section("Publishing")
    start = text.index(":", text.index("What is published now")) + 1
    said = text[start:text.index(".", start)]  # "reproduction_study at 68e0943; fig13 and ... at ..."
    claims = re.findall(r"((?:[a-z0-9_]+, )*[a-z0-9_]+(?: and [a-z0-9_]+)?) at ([0-9a-f]{7,40})", said.replace("\n", " "))
    named = {exp: commit for names, commit in claims for exp in re.split(r", | and ", names)}
    published = sorted(p.name for p in REPORTS.iterdir() if (p / "run.json").exists())
    assert sorted(named) == published
    for exp, commit in named.items():
        assert json.loads((REPORTS / exp / "run.json").read_text())["git_commit"].startswith(commit), exp


def test_the_config_groups_table_lists_every_option_of_every_group():
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `(\w+)` \| (.*?) \|", _section("Config groups"), re.M)}
    for group in ("dataset", "segmenter", "matching", "tracking", "report", "experiment"):
        options = sorted(p.stem for p in (PROJECT_ROOT / "conf" / group).glob("*.yaml"))
        assert sorted(re.findall(r"`([\w-]+)`", rows[group])) == options, group
