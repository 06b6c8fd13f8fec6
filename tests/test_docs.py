"""The documentation: the site builds strictly, generated pages are current, and every command it
prints is checked by a test as printed.

Every line of a ``bash`` block of README.md, CONTRIBUTING.md and docs/ is a command (a line
ending in ``\\`` continues on the next). Each is checked in one of three ways, and
:func:`test_every_command_of_the_docs_is_checked` fails on a command that none covers:

- **run**: run as printed, from an empty folder, by a test of the slow tier: the "Add ..." pages
  (tests/test_readme_extending.py), the failing forms of "Run part of a sweep" and the fit store's
  command (here);
- **validated**: a ``tumbench`` command whose run takes minutes or needs a cluster, a server or
  data that CI does not have. It is composed as the CLI composes it, and every job it would launch
  goes through the checks a run makes before any work (:func:`pipeline.hydra_callbacks.validate_jobs`,
  the one validation pass), in this process. Placeholders are replaced first (:data:`PLACEHOLDERS`);
- **program**: another program's command (``git``, ``mlflow server``, ``pip``, ``export``): the
  program must be installed, and the test command is the CI's own (``.ci/run``).
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline import PROJECT_ROOT

sys.path.insert(0, str(PROJECT_ROOT / "tools"))
import gen_docs  # noqa: E402

DOCS = PROJECT_ROOT / "docs"
_FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)
#: The "Add ..." pages: their first bash block is run as printed by tests/test_readme_extending.py.
ADD_PAGES = {f"docs/how-to/add-{what}.md" for what in ("segmenter", "dataset", "metric", "experiment")}
#: The page whose second bash block holds commands that must fail, each as the page says.
SWEEP_PAGE = "docs/how-to/part-of-a-sweep.md"
#: Programs other than tumbench the docs call by name; they must be installed.
PROGRAMS = {"git", "mlflow", "export", "python3", "python", "mkdir", "pip", "mkdocs", "tumbench-publish"}


def doc_files() -> list[Path]:
    """README.md, CONTRIBUTING.md and every page of docs/ (not the published reports it links)."""
    pages = sorted(p for p in DOCS.rglob("*.md") if "reports" not in p.relative_to(DOCS).parts)
    return [PROJECT_ROOT / "README.md", PROJECT_ROOT / "CONTRIBUTING.md", *pages]


def bash_blocks(path: Path) -> list[str]:
    return [body for lang, body in _FENCE.findall(path.read_text()) if lang == "bash"]


def block_commands(block: str) -> list[str]:
    """The commands of one bash block: a line ending in ``\\``, or inside an open quote, goes on
    with the next; comments and blank lines are dropped."""
    out, pending = [], ""
    for line in block.splitlines():
        pending = f"{pending}\n{line}" if pending else line
        if pending.endswith("\\"):
            pending = pending[:-1].rstrip() + " "
            continue
        try:
            shlex.split(pending, comments=True)
        except ValueError:  # a quote still open
            continue
        if pending.strip() and not pending.strip().startswith("#"):
            out.append(re.sub(r"\s+\Z", "", pending.strip()))
        pending = ""
    assert not pending, f"unterminated command in a bash block: {pending!r}"
    return out


def doc_commands() -> list[tuple[str, int, str]]:
    """``(page, block number, command)`` of every command of the docs."""
    return [(str(path.relative_to(PROJECT_ROOT)), i, cmd)
            for path in doc_files() for i, block in enumerate(bash_blocks(path)) for cmd in block_commands(block)]


def _words(cmd: str) -> list[str]:
    return shlex.split(cmd, comments=True)


def _program(part: str) -> list[str]:
    """The words of one command without the ``VAR=value`` assignments before it."""
    words = _words(part)
    while words and re.match(r"^[A-Z_]+=", words[0]):
        words = words[1:]
    return words


def _tumbench_part(cmd: str) -> list[str] | None:
    """The ``tumbench`` invocation of a command line (after ``&&``, without ``VAR=value``), as words."""
    for part in cmd.split("&&"):
        words = _program(part)
        if words and Path(words[0]).name == "tumbench":
            return words[1:]
    return None


def how_checked(page: str, block: int, cmd: str) -> str:
    """``run``, ``validated`` or ``program``: how a test checks this command (see the module)."""
    if (page in ADD_PAGES and block == 0) or (page == SWEEP_PAGE and block == 1):
        return "run"
    if cmd.startswith("python -m pipeline.gmm.fit_store"):
        return "run"
    if _tumbench_part(cmd) is not None:
        return "validated"
    programs = {Path(_program(p)[0]).name for p in cmd.split("&&")}
    if programs <= PROGRAMS:
        return "program"
    raise AssertionError(f"{page}: no test checks the command {cmd!r}: make it one a test runs or validates")


def test_every_command_of_the_docs_is_checked():
    commands = doc_commands()
    assert len(commands) > 30
    kinds = {how_checked(*c) for c in commands}
    assert kinds == {"run", "validated", "program"}


# -- the site --------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_the_site_builds_strictly_and_offline(tmp_path):
    """`mkdocs build --strict`: a broken link, an unknown anchor, a page missing from the nav or a
    docstring mkdocstrings cannot read fails. The theme loads no web font (the build and the site
    work offline), and the site goes to a temporary folder, never into the checkout."""
    site = tmp_path / "site"
    mkdocs = Path(sys.executable).parent / "mkdocs"
    out = subprocess.run([str(mkdocs), "build", "--strict", "--site-dir", str(site)], cwd=PROJECT_ROOT,
                         capture_output=True, text=True, timeout=300, env=dict(os.environ, NO_MKDOCS_2_WARNING="1"))
    assert out.returncode == 0, out.stderr[-4000:]
    html = (site / "index.html").read_text()
    assert "fonts.googleapis.com" not in html and "fonts.gstatic.com" not in html
    api = (site / "reference" / "api" / "index.html").read_text()
    assert "fit" in api and "Segmenter" in api  # mkdocstrings rendered the docstrings
    assert (site / "reports" / "fig13" / "similarity_vs_tolerance.png").is_file()  # the published reports' figures


@pytest.mark.slow
def test_a_broken_link_fails_the_strict_build(tmp_path):
    """The site's settings make a broken link fatal: a one-page site with mkdocs.yml's theme,
    strictness and link checks (without the API pages' plugin, for speed) and a link to a missing
    page does not build."""
    import yaml

    config = yaml.safe_load((PROJECT_ROOT / "mkdocs.yml").read_text())
    config.update(nav=["index.md"], plugins=["search"])
    for key in ("not_in_nav", "exclude_docs", "site_dir"):
        config.pop(key, None)
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "index.md").write_text("# Home\n\n[gone](how-to/no-such-page.md)\n")
    (tmp_path / "mkdocs.yml").write_text(yaml.safe_dump(config))
    mkdocs = Path(sys.executable).parent / "mkdocs"
    out = subprocess.run([str(mkdocs), "build", "--site-dir", str(tmp_path / "site")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300, env=dict(os.environ, NO_MKDOCS_2_WARNING="1"))
    assert out.returncode != 0 and "no-such-page.md" in out.stderr, out.stderr[-2000:]


def _nav_pages(nav) -> list[str]:
    out = []
    for item in nav:
        for value in (item.values() if isinstance(item, dict) else [item]):
            out += _nav_pages(value) if isinstance(value, list) else [value]
    return out


def test_every_page_is_in_the_nav_under_its_kind():
    import yaml

    nav = yaml.safe_load((PROJECT_ROOT / "mkdocs.yml").read_text())["nav"]
    sections = {k: _nav_pages(v) for item in nav for k, v in item.items() if isinstance(v, list)}
    assert list(sections) == ["Tutorials", "How-to guides", "Reference", "Background"]
    pages = sorted(str(p.relative_to(DOCS)) for p in doc_files()[2:])
    assert sorted(_nav_pages(nav)) == pages
    for kind, folder in (("Tutorials", "tutorials"), ("How-to guides", "how-to"), ("Reference", "reference"),
                         ("Background", "background")):
        assert all(p.startswith(folder + "/") for p in sections[kind]), kind
    wanted = ["add-segmenter", "add-dataset", "add-metric", "add-experiment", "part-of-a-sweep", "mlflow", "cluster",
              "publish"]
    assert [Path(p).stem for p in sections["How-to guides"]] == wanted


# -- generated pages ---------------------------------------------------------------------------------------
def test_generated_pages_are_current():
    """docs/reference/config.md, docs/reference/records.md and the README's verdict are what
    tools/gen_docs.py makes of conf/, the metric registry, pipeline/records.py and reports/."""
    assert gen_docs.stale() == [], "stale: run `python tools/gen_docs.py` and commit the result"


def test_a_new_key_makes_the_config_page_stale(tmp_path, monkeypatch):
    """The staleness check sees a change of conf/: a key added to a copy of the config is a row of
    the page that the committed page lacks."""
    conf = tmp_path / "conf"
    shutil.copytree(PROJECT_ROOT / "conf", conf)
    with open(conf / "matching" / "paper.yaml", "a") as fh:
        fh.write("# A key added after the page was generated.\nnew_key: 7\n")
    monkeypatch.setattr(gen_docs, "CONF", conf)
    page = gen_docs.config_page()
    assert "| `matching.new_key` | `7` | A key added after the page was generated. |" in page
    assert page != (DOCS / "reference" / "config.md").read_text()
    assert DOCS / "reference" / "config.md" in gen_docs.stale()


def test_config_page_has_every_key_of_every_option_and_every_metric():
    from evaluation.metrics.registry import METRICS

    page = (DOCS / "reference" / "config.md").read_text()
    for group in gen_docs.GROUPS:
        for path in (PROJECT_ROOT / "conf" / group).glob("*.yaml"):
            assert f"### `{group}={path.stem}`" in page
    for key in ("matching.tolerance", "matching.chance.draws", "segmenter.reg_covar", "tracking.uri", "report.dir"):
        assert f"| `{key}` |" in page, key
    for name in METRICS:
        assert f"| `{name}` |" in page, name
    records = (DOCS / "reference" / "records.md").read_text()
    from pipeline.records import RunRecord

    for field in RunRecord.__annotations__:
        assert f"| `{field}` |" in records, field


def test_yaml_keys_reads_defaults_nesting_and_comments(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("# @package _global_\n# the top\n\ntop: 1  # inline\n# about a\na:\n  # about b\n  b: '#x'\n"
                    "  c: [1, 2]\nlist:\n  - 1\nafter: null\n")
    assert gen_docs.yaml_keys(path) == [("top", "1", ""), ("a", None, "about a"), ("a.b", "'#x'", "about b"),
                                        ("a.c", "[1, 2]", ""), ("list", None, ""), ("after", "null", "")]


# -- commands: validated ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def listening_port():
    """A local TCP port that accepts connections: the MLflow server a validated command names
    (tumbench checks that the server accepts a connection before any work)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen(16)
        yield sock.getsockname()[1]


#: Placeholders of the docs' commands and what a test puts in their place ({mirror}: the data
#: mirror; {port}: :func:`listening_port`; {folder}: the user's folder).
PLACEHOLDERS = {
    "/path/to/data": "{mirror}",
    "/shared/tumbench-data": "{mirror}",
    "/shared/tumbench-cache": "{folder}/shared-cache",
    "/data/tum/poses_train.bvh": "{folder}/poses_train.bvh",
    "<mlflow-host>:5000": "127.0.0.1:{port}",
    "127.0.0.1:5000": "127.0.0.1:{port}",
}


def _validated() -> list[tuple[str, int, str]]:
    return [c for c in doc_commands() if c[2] and _tumbench_part(c[2]) is not None and how_checked(*c) == "validated"]


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory, data_mirror, listening_port):
    """A user's folder holding the files of every "Add ..." page, importable, as the working
    directory of the validated commands."""
    from test_readme_extending import SECTIONS, write_section

    folder = tmp_path_factory.mktemp("user")
    for what in SECTIONS:
        write_section(what, folder)
    (folder / "poses_train.bvh").write_text("")
    return folder


def _substitute(cmd: str, folder: Path, mirror: Path, port: int) -> str:
    for placeholder, value in PLACEHOLDERS.items():
        cmd = cmd.replace(placeholder, value.format(mirror=mirror, port=port, folder=folder))
    return cmd.replace("$PWD", str(folder))


def validate_command(words: list[str], folder: Path) -> int:
    """Compose ``tumbench <words>`` as the CLI does and put the jobs it would launch through the
    checks a run makes before any work (:func:`pipeline.hydra_callbacks.validate_jobs`). Hydra
    composes each job in about a second, so of a sweep's jobs only those are checked that bring a
    value of the command's own swept keys not checked yet: the first job, and for
    ``segmenter=a,b`` the first job of ``b`` (the experiment's own settings are its tests').
    Returns the number of jobs checked."""
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import open_dict

    import pipeline.hydra_callbacks as callbacks
    import pipeline.run_folder  # noqa: F401  (registers the resolvers of hydra.run.dir and hydra.sweep.dir)
    from pipeline.validation import import_user_modules

    flags = [w for w in words if w.startswith("-")]
    overrides = [w for w in words if not w.startswith("-")]
    parsed = OverridesParser.create().parse_overrides(overrides)
    plain = [o.input_line for o in parsed if not o.is_sweep_override()]
    swept = {o.get_key_element() for o in parsed if o.is_sweep_override()}
    every_job = callbacks.job_overrides

    def jobs_bringing_a_new_value(config):
        kept, seen = [], set()
        for job in every_job(config) or []:
            values = {o for o in job if o.split("=", 1)[0] in swept}
            if not kept or values - seen:
                kept.append(job)
                seen |= values
        return kept

    with initialize_config_dir(config_dir=str(PROJECT_ROOT / "conf"), version_base="1.3"):
        config = compose(config_name="config", overrides=plain, return_hydra_config=True)
        with open_dict(config):
            config.hydra.runtime.cwd = str(folder)
            config.hydra.runtime.output_dir = str(folder / "run")
            config.hydra.overrides.task = overrides
            if "-m" in flags or "--multirun" in flags:
                config.hydra.mode = "MULTIRUN"
        HydraConfig.instance().set_config(config)
        import_user_modules(config)
        callbacks.job_overrides = jobs_bringing_a_new_value
        try:
            return callbacks.validate_jobs(config)
        finally:
            callbacks.job_overrides = every_job


@pytest.mark.slow
@pytest.mark.parametrize("page, block, cmd", _validated(), ids=lambda v: v if isinstance(v, str) else "")
def test_a_validated_command_passes_every_check_a_run_makes_first(page, block, cmd, user_folder, data_mirror,
                                                                  listening_port, monkeypatch):
    words = _tumbench_part(_substitute(cmd, user_folder, data_mirror, listening_port))
    if any("hydra/launcher=ray" in w for w in words):
        pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="the ray extra is not installed")
    monkeypatch.chdir(user_folder)
    monkeypatch.syspath_prepend(str(user_folder))
    monkeypatch.setenv("TUMBENCH_DATA_MIRROR", str(data_mirror))
    assert validate_command(words, user_folder) >= 1


# -- commands: run as printed ----------------------------------------------------------------------------
def _page(rel: str) -> str:
    return (PROJECT_ROOT / rel).read_text()


@pytest.mark.slow
def test_the_failing_forms_of_a_partial_sweep_exit_2_saying_what_the_page_says(tmp_path, data_mirror):
    """Each command of the page's second block, run as printed, exits 2 before any job, and prints
    the message the page shows for it (its first line)."""
    import preloaded

    page = _page(SWEEP_PAGE)
    shown = [body.strip().splitlines()[0] for body in re.findall(r"^ *```text\n(.*?)^ *```", page, re.S | re.M)]
    commands = block_commands(bash_blocks(PROJECT_ROOT / SWEEP_PAGE)[1])
    assert len(commands) == len(shown) == 4
    env = dict(os.environ, TUMBENCH_DATA_MIRROR=str(data_mirror))
    for cmd, message in zip(commands, shown):
        args = _tumbench_part(cmd)
        out = preloaded.run([str(Path(sys.executable).parent / "tumbench"), *args], cwd=tmp_path, env=env, timeout=300)
        assert out.returncode == 2, (cmd, out.stdout[-2000:], out.stderr[-2000:])
        assert message in out.stdout + out.stderr, (cmd, message, out.stderr[-2000:])
        assert not (tmp_path / "multirun").exists() and not (tmp_path / "outputs").exists(), cmd


def test_the_fit_store_commands_run_as_printed(tmp_path, monkeypatch):
    """`python -m pipeline.gmm.fit_store` and `--clear`, as printed, on an empty working folder."""
    commands = [c for _, _, c in doc_commands() if c.startswith("python -m pipeline.gmm.fit_store")]
    assert commands == ["python -m pipeline.gmm.fit_store", "python -m pipeline.gmm.fit_store --clear"]
    for cmd in commands:
        out = subprocess.run([sys.executable, *_words(cmd)[1:]], cwd=tmp_path, capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0, (cmd, out.stderr)


def test_the_programs_the_docs_call_are_installed_and_the_test_command_is_the_ci_s():
    for page, block, cmd in doc_commands():
        if how_checked(page, block, cmd) == "program":
            for part in cmd.split("&&"):
                words = _program(part)
                program = Path(words[0]).name
                assert program == "export" or shutil.which(program) or (Path(sys.executable).parent / program).exists(), \
                    (page, program)
                if program.startswith("python") and words[1:] and words[1].endswith(".py"):
                    assert (PROJECT_ROOT / words[1]).is_file(), (page, words[1])  # a benchmark's script
    ci = (PROJECT_ROOT / ".ci" / "run").read_text()
    test_command = ('python3 -m venv .venv && .venv/bin/pip install -q -e ".[test]" && '
                    '.venv/bin/python -m pytest -q -n auto --dist worksteal')
    assert test_command in ci.splitlines()
    assert test_command in [c for _, _, c in doc_commands()]
