"""The host package needs no Linux-only call: with the Linux-only names removed (as on macOS or
Windows: no MAP_POPULATE, no MADV_DONTNEED, no os.sched_getaffinity), the commands give the same
output as here."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

GOLDEN = Path(__file__).resolve().parents[2] / "tests" / "data" / "golden-v1.1.imlog"

_STRIP = """
import mmap, os, sys
for name in ("MAP_POPULATE", "MADV_DONTNEED"):
    if hasattr(mmap, name):
        delattr(mmap, name)
if hasattr(os, "sched_getaffinity"):
    del os.sched_getaffinity
from imulog.cli import main
sys.exit(main(sys.argv[1:]))
"""


_PLAIN = "import sys\nfrom imulog.cli import main\nsys.exit(main(sys.argv[1:]))\n"


def _run(strip: bool, *args: str) -> dict:
    code = _STRIP if strip else _PLAIN
    r = subprocess.run([sys.executable, "-c", code, *args, "--json"], capture_output=True,
                       text=True, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.parametrize("command", ["info", "jitter", "analyze"])
def test_same_output_without_linux_only_calls(command: str) -> None:
    assert _run(True, command, str(GOLDEN)) == _run(False, command, str(GOLDEN))
