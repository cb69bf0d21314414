"""The FakeRobot tests need nothing but the harness: they pass with MuJoCo (and the rest of the
project) made unimportable, in a fresh interpreter."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FAKE_TESTS = ["tests/harness/test_controller_fake.py", "tests/harness/test_loop_fake.py",
              "tests/harness/test_operator_fake.py", "tests/harness/test_testing_doubles.py"]

# A meta-path hook that refuses the simulator, its dependencies and every non-harness package.
BLOCKER = r"""
import importlib.abc, sys
BLOCKED = ("mujoco", "mink", "sim", "server", "web", "hardware", "viser", "fastapi", "sqlalchemy")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"blocked for this test: {name}", name=name)
        return None
sys.meta_path.insert(0, Block())
try:
    import mujoco  # noqa: F401
except ModuleNotFoundError:
    pass
else:
    raise SystemExit("the import blocker does not work")
import pytest
code = pytest.main(sys.argv[1:])
leaked = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
print("LEAKED:", leaked)
raise SystemExit(code if not leaked else 99)
"""


def test_the_fake_robot_tests_pass_without_mujoco() -> None:
    done = subprocess.run([sys.executable, "-c", BLOCKER, "-q", "-p", "no:cacheprovider", "-m", "", *FAKE_TESTS],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    out = done.stdout + done.stderr
    assert done.returncode == 0, out[-3000:]
    assert "LEAKED: []" in out
    passed = re.search(r"(\d+) passed", out)
    assert passed and int(passed.group(1)) >= 30, out[-2000:]
    assert not re.search(r"\d+ (failed|errors?|skipped)", out), out[-2000:]


def test_importing_the_harness_and_its_test_doubles_loads_no_simulator() -> None:
    code = ("import sys, harness.episode, harness.testing, harness.vlm; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'mink', 'sim', 'server', 'web')))")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "[]"
