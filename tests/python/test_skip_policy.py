"""tests/skip_policy.py (docs/testing.md, "Skips"): a pytest run that skipped a test outside the
allow-list fails and names the test and its reason; the one allowed skip (tests/vcan outside its
VM) does not fail the run."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CONFTEST = (f"import sys\nsys.path.insert(0, {str(ROOT / 'tests')!r})\n"
            "from skip_policy import pytest_runtest_logreport, pytest_sessionfinish  # noqa: F401\n")


def _pytest(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", *args],
                          cwd=cwd, capture_output=True, text=True, timeout=120)


def test_a_skip_outside_the_allow_list_should_fail_the_run(tmp_path):
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    d = tmp_path / "tests" / "python"
    d.mkdir(parents=True)
    (d / "conftest.py").write_text(CONFTEST)
    (d / "test_s.py").write_text("import pytest\n\ndef test_ok():\n    pass\n\n"
                                 "def test_s():\n    pytest.skip('multicast is missing')\n")
    r = _pytest(tmp_path, "tests/python")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "SKIP POLICY: 1 test(s) skipped outside the allow-list" in r.stdout
    assert "tests/python/test_s.py::test_s: multicast is missing" in r.stdout
    # the same run without the skip passes
    (d / "test_s.py").write_text("def test_ok():\n    pass\n")
    assert _pytest(tmp_path, "tests/python").returncode == 0


def test_the_vcan_tests_outside_their_vm_should_be_the_allowed_skip():
    r = _pytest(ROOT, "tests/vcan")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "skipped" in r.stdout and "SKIP POLICY" not in r.stdout


def test_a_host_without_multicast_should_fail_the_bus_tests_not_skip_them(monkeypatch, request):
    import conftest  # tests/python/conftest.py

    monkeypatch.setattr(conftest, "multicast_ok", lambda: False)
    with pytest.raises(pytest.fail.Exception, match="IPv4 multicast is not available on this host"):
        request.getfixturevalue("mcast_addr")
