"""scripts/include_cycles.py (make check-layers): it finds the include cycles it must find."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "include_cycles.py"


def _run(tmp_path: Path, files: dict[str, str]) -> subprocess.CompletedProcess[str]:
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return subprocess.run([sys.executable, str(SCRIPT), str(tmp_path)], capture_output=True, text=True)


def test_a_source_that_includes_a_header_including_its_own_should_be_a_module_cycle(tmp_path: Path) -> None:
    r = _run(tmp_path, {
        "app.h": '#include "proto.h"\n',
        "app.c": '#include "app.h"\n',
        "proto.h": "int p;\n",
        "proto.c": '#include "proto.h"\n#include "app.h"\n',
    })
    assert r.returncode == 1
    assert "modules" in r.stdout and "app -> proto" in r.stdout and "proto -> app" in r.stdout


def test_headers_that_include_each_other_should_be_a_file_cycle(tmp_path: Path) -> None:
    r = _run(tmp_path, {"a.h": '#include "b.h"\n', "b.h": '#include "c.h"\n', "c.h": '#include "a.h"\n'})
    assert r.returncode == 1
    assert "files" in r.stdout and "c.h -> a.h" in r.stdout


def test_a_layered_directory_should_pass(tmp_path: Path) -> None:
    r = _run(tmp_path, {
        "app.h": '#include "proto.h"\n#include <stdint.h>\n',
        "app.c": '#include "app.h"\n#include "proto.h"\n',
        "proto.h": '#include "status.h"\n',
        "proto.c": '#include "proto.h"\n#include "other/app.h"\n',  # not a file of the directory: ignored
        "status.h": "int s;\n",
    })
    assert r.returncode == 0, r.stdout
    assert "none" in r.stdout


def test_the_firmware_application_should_have_no_include_cycle() -> None:
    r = subprocess.run([sys.executable, str(SCRIPT), str(ROOT / "firmware" / "app")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout
