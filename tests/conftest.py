"""Test set-up shared by the whole suite.

The ``ros`` marker (pyproject.toml) is on every test that needs DDS or rclpy; ``pytest -m "not ros"`` runs
the pure suite. A file that needs ROS throughout says so at its top with ``pytestmark = pytest.mark.ros``
(and may import rclpy at module level): a run that deselects ``ros`` does not even import it, since
collecting it would load rclpy. At the end of such a run, rclpy in ``sys.modules`` fails the run: some pure
test, or a helper it imports, loaded it.
"""

import ast
import sys
from pathlib import Path

import pytest

# Import the working tree, not a stale installed copy.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _selects_ros(config: pytest.Config) -> bool:
    """Whether the -m expression keeps a test marked ``ros`` (and nothing else)."""
    markexpr = config.getoption("markexpr", "")
    if not markexpr:
        return True
    try:
        from _pytest.mark.expression import Expression  # what -m itself uses; no public API for it
    except ImportError:  # pragma: no cover - a pytest without it: collect everything, as -m would
        return True
    return Expression.compile(markexpr).evaluate(lambda name, **_: name == "ros")


def _marked_ros_throughout(path: Path) -> bool:
    """Whether ``path`` has a module-level ``pytestmark`` that includes ``pytest.mark.ros``."""
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"))
    except (OSError, SyntaxError, ValueError):
        return False  # let pytest's own collection report it
    for stmt in tree.body:
        targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target] if isinstance(
            stmt, ast.AnnAssign) else []
        if any(isinstance(t, ast.Name) and t.id == "pytestmark" for t in targets) and stmt.value is not None:
            if any(isinstance(n, ast.Attribute) and n.attr == "ros" and ast.unparse(n.value).endswith("mark")
                   for n in ast.walk(stmt.value)):
                return True
    return False


def pytest_ignore_collect(collection_path: Path, config: pytest.Config) -> bool | None:
    if collection_path.suffix == ".py" and collection_path.name.startswith("test_") \
            and not _selects_ros(config) and _marked_ros_throughout(collection_path):
        return True
    return None


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    if _selects_ros(session.config):
        # Shared memory of the processes the ROS tests killed outright (only files no live process holds).
        from swarmnav.launch.shm import clean_zombies

        clean_zombies()
    if not _selects_ros(session.config) and "rclpy" in sys.modules:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        line = ("rclpy was imported by a run that deselects the ros marker: mark the test that needs it "
                "(pytest.mark.ros, or pytestmark = pytest.mark.ros for a whole file)")
        if reporter is not None:
            reporter.write_line(f"ERROR: {line}", red=True)
        else:  # pragma: no cover - without the terminal plugin
            print(f"ERROR: {line}", file=sys.stderr)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
