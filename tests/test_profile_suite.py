"""benchmarks/profile_suite.py charges each CPU second to the test that spent it, and counts the
whole process tree in its total."""

from __future__ import annotations

import importlib.util
import os
import textwrap

from pipeline import PROJECT_ROOT

SPINNING_TESTS = textwrap.dedent('''
    import subprocess, sys, time

    def spin(seconds):
        end = time.process_time() + seconds
        while time.process_time() < end:
            pass

    def test_spins_itself():
        spin(0.25)

    def test_spins_in_a_child():
        code = "import time\\nend = time.process_time() + 0.25\\nwhile time.process_time() < end: pass"
        subprocess.run([sys.executable, "-c", code], check=True)
''')


def _profile_suite():
    spec = importlib.util.spec_from_file_location("profile_suite", PROJECT_ROOT / "benchmarks" / "profile_suite.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_cpu_is_charged_to_the_test_that_spent_it_and_the_total_counts_every_process(tmp_path):
    (tmp_path / "test_spinning.py").write_text(SPINNING_TESTS)
    run = _profile_suite().run_suite(["-n", "0", str(tmp_path / "test_spinning.py")],
                                     {k: v for k, v in os.environ.items() if k != "PYTEST_XDIST_WORKER"})
    assert "2 passed" in run["summary"]
    tests = {r["test"].split("::")[-1]: r for r in run["tests"]}
    assert set(tests) == {"test_spins_itself", "test_spins_in_a_child"}
    itself, child = tests["test_spins_itself"], tests["test_spins_in_a_child"]
    assert itself["own"] >= 0.2 and itself["processes"] < 0.1
    assert child["processes"] >= 0.2 and child["own"] < 0.2
    # The total is the process tree's: pytest's own start-up on top of both tests' seconds.
    assert run["user"] + run["sys"] >= itself["own"] + child["processes"] + 0.1
    assert not any(r["slow"] for r in run["tests"]) and {r["worker"] for r in run["tests"]} == {"main"}


def test_the_end_to_end_tests_run_first_the_costliest_first_of_all():
    """conftest's order: slow tests before the rest, the larger ``cost_s`` first, otherwise as
    collected (with `-n auto` a long test that starts last runs alone at the end)."""
    import pytest

    from conftest import _schedule_key

    class Item:
        def __init__(self, name, mark=None):
            self.name, self.mark = name, mark

        def get_closest_marker(self, name):
            return self.mark if name == "slow" else None

    items = [Item("fast"), Item("slow"), Item("slow 5", pytest.mark.slow(cost_s=5).mark), Item("slow again"),
             Item("slow 30", pytest.mark.slow(cost_s=30).mark), Item("fast again")]
    items[1].mark = items[3].mark = pytest.mark.slow.mark
    assert [i.name for i in sorted(items, key=_schedule_key)] == [
        "slow 30", "slow 5", "slow", "slow again", "fast", "fast again"]
