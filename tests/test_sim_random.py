"""Deterministic getrandom()/getentropy() under imusim (docs/simulator.md "What the library
interposes").

A small client (python with ctypes, calling the libc symbols the preload replaces) draws bytes
under ``imusim``: the same seed gives the same bytes in real and in virtual time, another seed
other bytes, and the bytes are exactly the documented stream of the seed.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from simrun import IMUSIM

CLIENT = r"""
import ctypes, ctypes.util, json, sys
libc = ctypes.CDLL(None, use_errno=True)
libc.getrandom.restype = ctypes.c_ssize_t
libc.getrandom.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint]
libc.getentropy.argtypes = [ctypes.c_void_p, ctypes.c_size_t]

def rnd(n, flags=0):
    b = ctypes.create_string_buffer(n)
    r = libc.getrandom(b, n, flags)
    return (b.raw[:r].hex() if r >= 0 else None), r, ctypes.get_errno()

def ent(n):
    b = ctypes.create_string_buffer(max(n, 1))
    r = libc.getentropy(b, n)
    return (b.raw[:n].hex() if r == 0 else None), r, ctypes.get_errno()

out = {"a": rnd(13), "b": rnd(16, 1), "c": ent(32),
       "bad_flags": rnd(4, 0x80)[1:], "too_long": ent(257)[1:]}
json.dump(out, sys.stdout)
"""

MASK = (1 << 64) - 1
SALT = 0x52414E444F4D2121  # "RANDOM!!", SIM_RANDOM_SALT


def mix64(x: int) -> int:
    """splitmix64 finaliser, as sim_noise_mix64."""
    x = (x + 0x9E3779B97F4A7C15) & MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & MASK
    return x ^ (x >> 31)


def stream(seed: int, sizes: list[int], first: int = 0) -> list[str]:
    """The documented stream from word `first` on: word i = mix64(key + i), whole words per
    call, little-endian."""
    key = mix64(seed ^ SALT)
    i, out = first, []
    for n in sizes:
        words = (n + 7) // 8
        raw = b"".join(mix64((key + i + j) & MASK).to_bytes(8, "little") for j in range(words))
        out.append(raw[:n].hex())
        i += words
    return out


def draw(tmp_path: Path, *args: str) -> dict[str, list]:
    """Run the client under imusim with the given imusim options."""
    script = tmp_path / "client.py"
    script.write_text(CLIENT)
    proc = subprocess.run([str(IMUSIM), *args, "--", sys.executable, str(script)],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@pytest.mark.usefixtures("firmware")
def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path: Path) -> None:
    a = draw(tmp_path, "--seed", "7")
    b = draw(tmp_path, "--seed", "7")
    v = draw(tmp_path, "--seed", "7", "--virtual-time")
    c = draw(tmp_path, "--seed", "8")
    for key in ("a", "b", "c"):
        assert a[key] == b[key] == v[key]
        assert a[key][0] != c[key][0]
    assert [a[k][1] for k in ("a", "b", "c")] == [13, 16, 0]


def stream_position(seed: int, got: dict[str, list]) -> int | None:
    """The word index at which the client's three draws start in the seed's stream (the
    interpreter draws a few words of its own at start-up), None if they are not there."""
    want = [got[k][0] for k in ("a", "b", "c")]
    for first in range(4096):
        if stream(seed, [13, 16, 32], first) == want:
            return first
    return None


@pytest.mark.usefixtures("firmware")
def test_bytes_are_the_documented_stream_of_the_scenario_seed(tmp_path: Path) -> None:
    scn = tmp_path / "s.ini"
    scn.write_text("seed = 0x1234\n")
    got = draw(tmp_path, "--scenario", str(scn))
    assert stream_position(0x1234, got) is not None
    assert stream_position(0x1235, got) is None
    # the default seed is 1
    assert stream_position(1, draw(tmp_path)) is not None


@pytest.mark.usefixtures("firmware")
def test_errors_as_libc(tmp_path: Path) -> None:
    got = draw(tmp_path, "--seed", "3")
    assert got["bad_flags"] == [-1, 22]  # EINVAL
    assert got["too_long"] == [-1, 5]  # EIO
