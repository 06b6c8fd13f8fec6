"""What the README, the docs, CONTRIBUTING.md and reports/README.md state about the published
reports and the config is what they hold."""

from __future__ import annotations

import json
import re

from pipeline import PROJECT_ROOT

README = (PROJECT_ROOT / "README.md").read_text()
REPORTS = PROJECT_ROOT / "reports"
DOCS = PROJECT_ROOT / "docs"


def _section(text: str, title: str) -> str:
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end != -1 else len(text)]


def _published() -> list[str]:
    return sorted(p.name for p in REPORTS.iterdir() if (p / "run.json").exists())


def test_the_quoted_fig13_table_is_the_published_one_whole():
    section = _section((DOCS / "tutorials" / "reproduce-fig13.md").read_text(), "The reproduced table")
    quoted = section[section.index("holds whole:\n\n") + len("holds whole:\n\n"):section.index("\n\nBeside chance")]
    assert quoted == (REPORTS / "fig13" / "table.md").read_text().rstrip("\n"), (
        "republished? copy reports/fig13/table.md into docs/tutorials/reproduce-fig13.md, 'The reproduced table'")


def test_each_report_is_said_to_be_published_at_the_commit_its_run_json_names():
    text = _section((PROJECT_ROOT / "CONTRIBUTING.md").read_text(), "Publishing and republishing")
    start = text.index(":", text.index("What is published now")) + 1
    said = text[start:text.index(".", start)]  # "reproduction_study at 68e0943; fig13 and ... at ..."
    claims = re.findall(r"((?:[a-z0-9_]+, )*[a-z0-9_]+(?: and [a-z0-9_]+)?) at ([0-9a-f]{7,40})", said.replace("\n", " "))
    named = {exp: commit for names, commit in claims for exp in re.split(r", | and ", names)}
    assert sorted(named) == _published()
    for exp, commit in named.items():
        assert json.loads((REPORTS / exp / "run.json").read_text())["git_commit"].startswith(commit), exp


def test_the_config_groups_table_lists_every_option_of_every_group():
    text = (DOCS / "reference" / "config-groups.md").read_text()
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `(\w+)` \| (.*?) \|", text, re.M)}
    for group in ("dataset", "segmenter", "matching", "tracking", "report", "experiment"):
        options = sorted(p.stem for p in (PROJECT_ROOT / "conf" / group).glob("*.yaml"))
        assert sorted(re.findall(r"`([\w-]+)`", rows[group])) == options, group


# -- the README --------------------------------------------------------------------------------------------
def test_the_readme_fits_on_two_screens_with_the_verdict_and_a_figure_on_the_first():
    lines = README.splitlines()
    assert len(lines) <= 150
    first_screen = "\n".join(lines[:40])
    assert "## The verdict on the paper" in first_screen and "does not reproduce" in first_screen
    (figure,) = re.findall(r"!\[[^\]]*\]\((reports/[^)]+\.png)\)", first_screen)
    assert (PROJECT_ROOT / figure).is_file()
    # The verdict's numbers are generated from the published reports (tests/test_docs.py holds the
    # block to what tools/gen_docs.py makes of them); here, that they are the report's own.
    record = next(json.loads(l) for l in (REPORTS / "fig13" / "records.jsonl").read_text().splitlines()
                  if json.loads(l)["status"] == "success")
    assert f"**{100 * record['similarity']:.2f}%**" in first_screen and "**90.54%**" in first_screen


def test_the_readme_quick_start_sets_the_mirror_before_the_run_and_keeps_the_ci_test_command():
    blocks = re.findall(r"^```bash\n(.*?)^```", _section(README, "Quick start"), re.S | re.M)
    run, test = blocks
    # The offline variable comes first, commented out: copied whole, the block runs (with internet).
    assert run.splitlines()[0].startswith("# export TUMBENCH_DATA_MIRROR=")
    assert run.splitlines()[1].endswith("&& .venv/bin/tumbench")
    ci_line = next(l for l in (PROJECT_ROOT / ".ci" / "run").read_text().splitlines() if l.startswith("python3 -m venv"))
    assert test.strip() == ci_line  # the CI runs the README's test command, verbatim


def test_the_readme_experiment_table_has_every_experiment_with_its_command_and_report():
    rows = re.findall(r"^\| `(\w+)` \| [^|]+ \| `([^`]+)` \| ([^|]+) \|$", _section(README, "Experiments"), re.M)
    experiments = sorted(p.stem for p in (PROJECT_ROOT / "conf" / "experiment").glob("*.yaml"))
    assert sorted(name for name, _, _ in rows) == experiments
    for name, command, report in rows:
        assert command == ("tumbench" if name == "fig13" else f"tumbench experiment={name}")
        if name in _published():
            assert f"(reports/{name}/index.md)" in report, name
        else:
            assert report.strip() == "not published", name


def test_the_readme_links_resolve():
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README):
        if not target.startswith("http"):
            assert (PROJECT_ROOT / target).exists(), target


# -- reports/README.md ------------------------------------------------------------------------------------
def test_reports_readme_has_one_line_per_published_experiment_quoting_its_report():
    text = (REPORTS / "README.md").read_text()
    lines = [l for l in text.splitlines() if l.startswith("- [")]
    named = [re.match(r"- \[(\w+)\]\((\w+)/index\.md\)", l).groups() for l in lines]
    assert [a for a, b in named] == [b for a, b in named]
    assert sorted(a for a, _ in named) == _published()
    for line, (exp, _) in zip(lines, named):
        command = re.search(r"\(`([^`]+)`\)", line).group(1)
        assert command == ("tumbench" if exp == "fig13" else f"tumbench experiment={exp}"), exp
        (quote,) = re.findall(r'"([^"]+)"', line.replace('\\"', ""))
        report = " ".join((REPORTS / exp / "index.md").read_text().split())
        assert " ".join(quote.split()) in report, (exp, quote)
        (figure,) = re.findall(r"Figure: \[[^\]]+\]\(([^)]+)\)", line)
        assert (REPORTS / figure).is_file() and figure.startswith(f"{exp}/"), figure


def test_publishing_leaves_reports_readme_alone(tmp_path, monkeypatch):
    """reports/README.md sits beside the experiments' folders: publishing replaces only
    reports/<experiment>/, and its git check allows changes under reports/."""
    import shutil

    import pipeline.publish as publish_mod

    monkeypatch.setattr(publish_mod, "check_git", lambda commit: "HEAD")
    reports = tmp_path / "reports"
    reports.mkdir()
    shutil.copy(REPORTS / "README.md", reports / "README.md")
    publish_mod.publish(shutil.copytree(REPORTS / "fig13", tmp_path / "run"), reports_root=reports)
    assert (reports / "README.md").read_text() == (REPORTS / "README.md").read_text()
    assert sorted(p.name for p in reports.iterdir() if not p.name.startswith(".")) == ["README.md", "fig13"]
