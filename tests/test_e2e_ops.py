"""imulogd operations end to end: the config file and --check-config, --self-test under the
simulator (pass, a stuck gyro, an absent chip), the system options (privilege drop, SCHED_FIFO,
affinity, mlockall), the systemd unit, make install and the cross build.

Every recording runs ``--mode timer`` (a mode that is always built in) under virtual time where
timing matters; the privilege-drop test that reads /proc uses real time but asserts no timing.
"""

from __future__ import annotations

import os
import pwd
import re
import shutil
import signal
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from simrun import FW, IMULOGD, IMUSIM, ROOT

EXAMPLE = ROOT / "firmware" / "imulogd.conf.example"
UNIT = ROOT / "firmware" / "imulogd.service"
AS_ROOT = os.geteuid() == 0


def _run(*args: str | Path, scenario: str | None = None, tmp: Path | None = None,
         sim: bool = True, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    cmd: list[str] = []
    if sim:
        cmd = [str(IMUSIM), "--virtual-time"]
        if scenario is not None:
            assert tmp is not None
            (tmp / "scenario.ini").write_text(scenario)
            cmd += ["--scenario", str(tmp / "scenario.ini")]
        cmd.append("--")
    cmd += [str(IMULOGD), *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)


def _conf(tmp: Path, out: Path, **over: str) -> Path:
    """The shipped example with out, mode timer and the given key = value replacements."""
    text = EXAMPLE.read_text()
    over = {"out": f"{out}/", "mode": "timer", **over}
    for key, value in over.items():
        text, n = re.subn(rf"(?m)^{key}\s*=.*$", f"{key} = {value}", text)
        assert n == 1, key
    path = tmp / "imulogd.conf"
    path.write_text(text)
    return path


# ---- config file and --check-config ----

def test_check_config_prints_what_reads_back(tmp_path: Path) -> None:
    conf = _conf(tmp_path, tmp_path, rate="400", rotate_size="64M", rt_priority="0", mlock="no")
    r = _run("--config", conf, "--check-config", "--watermark", "8", sim=False)
    assert r.returncode == 0, r.stderr
    assert "[acquisition]\nmode = timer\nrate = 400\nwatermark = 8\n" in r.stdout
    assert f"out = {tmp_path}/\n" in r.stdout and "rotate_size = 64M\n" in r.stdout
    dumped = tmp_path / "dump.conf"
    dumped.write_text(r.stdout)
    again = _run("--config", dumped, "--check-config", sim=False)
    assert again.returncode == 0, again.stderr
    assert again.stdout == r.stdout


@pytest.mark.parametrize(("over", "args", "message"), [
    ({"rate": "300"}, (), r":\d+: invalid \[acquisition\] rate '300': supported rates are"),
    ({"watermark": "0"}, (), r":\d+: invalid \[acquisition\] watermark '0': must be a sample"),
    ({}, ("--user", "no-such-user-imulog"), r"--user no-such-user-imulog: no such user"),
    ({}, ("--out", "/nonexistent-imulog/"), r"output directory /nonexistent-imulog/ does not"),
    ({}, ("--cpu", "1023"), r"--cpu 1023: no such CPU available to this process"),
])
def test_check_config_refuses(tmp_path: Path, over: dict[str, str], args: tuple[str, ...],
                              message: str) -> None:
    conf = _conf(tmp_path, tmp_path, **over)
    r = _run("--config", conf, "--check-config", *args, sim=False)
    assert r.returncode == 2
    assert r.stdout == ""
    first = r.stderr.splitlines()[0]
    assert first.startswith("imulogd: ") and re.search(message, first), first


def test_unknown_key_names_file_and_line(tmp_path: Path) -> None:
    conf = tmp_path / "bad.conf"
    conf.write_text("[acquisition]\nrate = 200\nodr = 200\n")
    r = _run("--config", conf, "--mode", "timer", "--check-config", sim=False)
    assert r.returncode == 2
    assert r.stderr.splitlines()[0] == (
        f"imulogd: {conf}:3: unknown key 'odr' in [acquisition] (keys: mode, rate, watermark, "
        "int_active, duration, status_interval)")


def test_recording_from_the_config_file(tmp_path: Path) -> None:
    conf = _conf(tmp_path, tmp_path, duration="0.5", rt_priority="0", mlock="no", rate="100")
    r = _run("--config", conf, "--quiet")
    assert r.returncode == 0, r.stderr
    made = list(tmp_path.glob("imulog-*.imlog"))
    assert len(made) == 1 and r.stdout == f"recording to {made[0]}\n"
    # the command line overrides the file's out
    out = tmp_path / "cli.imlog"
    r = _run("--config", conf, "--quiet", "--out", out)
    assert r.returncode == 0, r.stderr
    assert out.is_file() and r.stdout == f"recording to {out}\n"


# ---- --self-test ----

SELFTEST_LINE = re.compile(r"^(FXAS21002C|MMA8451Q) [XYZ]: deflection [+-]\d+\.\d+ (dps|g) "
                           r"\(pass [\d.]+\.\.[\d.]+\)( FAILED)?$")


def test_self_test_passes_on_the_simulated_chips() -> None:
    r = _run("--self-test")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 7 and lines[-1] == "self-test passed"
    assert all(SELFTEST_LINE.match(line) and "FAILED" not in line for line in lines[:6])
    # the simulator's FXAS21002C deflection: 8191 LSB at +-250 dps = +64.0 dps
    assert lines[0] == "FXAS21002C X: deflection +64.0 dps (pass 50..80)"
    assert lines[5].startswith("MMA8451Q Z: deflection +0.99")


def test_self_test_fails_on_a_stuck_gyro(tmp_path: Path) -> None:
    r = _run("--self-test", scenario="[fault]\ntype = stuck\nchip = gyro\n", tmp=tmp_path)
    assert r.returncode == 6, r.stderr
    lines = r.stdout.splitlines()
    assert all(SELFTEST_LINE.match(line) for line in lines[:6])
    assert [line.endswith("FAILED") for line in lines[:6]] == [True] * 3 + [False] * 3
    assert lines[-1] == "self-test FAILED: 3 axes outside the pass band"


def test_self_test_absent_chip_is_a_setup_error(tmp_path: Path) -> None:
    r = _run("--self-test", scenario="[accel]\npresent = no\n", tmp=tmp_path)
    assert r.returncode == 3
    assert r.stderr.strip() == ("imulogd: no MMA8451Q at 0x1D on /dev/i2c-1: No such device or "
                                "address")
    r = _run("--self-test", "--sensors", "gyro", scenario="[accel]\npresent = no\n",
             tmp=tmp_path)
    assert r.returncode == 0, r.stderr


# ---- system options ----

@pytest.fixture()
def open_dir() -> Iterator[Path]:
    """A directory every user can write (pytest's tmp_path is private to root)."""
    d = Path(tempfile.mkdtemp(prefix="imulog-ops-"))
    d.chmod(0o1777)
    yield d
    shutil.rmtree(d)


@pytest.mark.skipif(not AS_ROOT, reason="the privilege drop needs root")
def test_user_drop_owns_the_file(open_dir: Path) -> None:
    nobody = pwd.getpwnam("nobody")
    r = _run("--mode", "timer", "--duration", "0.3", "--quiet", "--user", "nobody",
             "--out", f"{open_dir}/")
    assert r.returncode == 0, r.stderr
    (made,) = open_dir.glob("imulog-*.imlog")
    assert made.stat().st_uid == nobody.pw_uid and made.stat().st_gid == nobody.pw_gid


@pytest.mark.skipif(not AS_ROOT, reason="the privilege drop needs root")
def test_user_drop_in_proc_status(open_dir: Path) -> None:
    nobody = pwd.getpwnam("nobody")
    proc = subprocess.Popen([str(IMUSIM), "--", str(IMULOGD), "--mode", "timer", "--quiet",
                             "--user", "nobody", "--out", f"{open_dir}/"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()  # printed after the drop, before recording
        assert line.startswith("recording to "), proc.stderr.read() if proc.stderr else ""
        children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
        assert len(children) == 1
        status = Path(f"/proc/{children[0]}/status").read_text()
        uids = re.search(r"(?m)^Uid:\s+(.*)$", status)
        gids = re.search(r"(?m)^Gid:\s+(.*)$", status)
        groups = re.search(r"(?m)^Groups:(.*)$", status)
        assert uids and gids and groups
        assert uids.group(1).split() == [str(nobody.pw_uid)] * 4
        assert gids.group(1).split() == [str(nobody.pw_gid)] * 4
        assert "0" not in groups.group(1).split()
        assert re.search(r"(?m)^CapEff:\s+0+$", status)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)
    assert proc.returncode == 0


@pytest.mark.skipif(not AS_ROOT, reason="SCHED_FIFO and mlockall need root here")
def test_realtime_options_run(tmp_path: Path) -> None:
    r = _run("--mode", "timer", "--duration", "0.3", "--quiet", "--rt-priority", "10",
             "--cpu", "0", "--mlock", "--out", tmp_path / "rt.imlog")
    assert r.returncode == 0, r.stderr


def test_realtime_refused_names_the_fix(open_dir: Path) -> None:
    # as nobody (no CAP_SYS_NICE, RLIMIT_RTPRIO 0) SCHED_FIFO is refused: exit 3, one line
    cmd = [str(IMUSIM), "--virtual-time", "--", str(IMULOGD), "--mode", "timer",
           "--duration", "0.1", "--rt-priority", "50", "--out", f"{open_dir}/"]
    if AS_ROOT:
        cmd = ["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups",
               "--inh-caps=-all", "--bounding-set=-all", *cmd]
    env = {**os.environ, "PATH": os.environ.get("PATH", "/usr/bin:/bin")}
    r = subprocess.run(["prlimit", "--rtprio=0", *cmd], capture_output=True, text=True,
                       timeout=60, check=False, env=env)
    assert r.returncode == 3, r.stderr
    assert r.stderr.strip().splitlines()[-1] == (
        "imulogd: cannot set SCHED_FIFO priority 50: Operation not permitted (needs "
        "CAP_SYS_NICE or RLIMIT_RTPRIO >= 50, now 0; the service unit sets LimitRTPRIO=99)")
    assert list(open_dir.iterdir()) == []


# ---- the systemd unit and make install ----

REQUIRED_UNIT = {
    "ExecStart": "/usr/local/bin/imulogd --config /etc/imulog/imulogd.conf",
    "User": "imulog", "SupplementaryGroups": "i2c gpio", "DevicePolicy": "closed",
    "ProtectSystem": "strict", "ReadWritePaths": "/var/lib/imulog", "ProtectHome": "yes",
    "PrivateTmp": "yes", "NoNewPrivileges": "yes", "CapabilityBoundingSet": "",
    "LimitRTPRIO": "99", "LimitMEMLOCK": "infinity", "Restart": "on-failure",
    "KillSignal": "SIGTERM",
}


def _unit_keys(text: str) -> dict[str, list[str]]:
    keys: dict[str, list[str]] = {}
    for line in text.splitlines():
        if line and not line.startswith(("#", ";", "[")):
            k, _, v = line.partition("=")
            keys.setdefault(k.strip(), []).append(v.strip())
    return keys


def test_unit_has_the_hardening_keys() -> None:
    keys = _unit_keys(UNIT.read_text())
    for k, v in REQUIRED_UNIT.items():
        assert keys.get(k) == [v], k
    assert sorted(keys["DeviceAllow"]) == ["/dev/gpiochip0 rw", "/dev/i2c-1 rw"]
    assert "PrivateDevices" not in keys  # it would hide /dev/i2c-1
    assert "RestrictRealtime" not in keys  # it would forbid SCHED_FIFO


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="no systemd-analyze")
def test_unit_verifies(tmp_path: Path) -> None:
    unit = tmp_path / "imulogd.service"  # ExecStart must exist for verify: the built daemon
    unit.write_text(UNIT.read_text().replace("/usr/local/bin/imulogd", str(IMULOGD)))
    r = subprocess.run(["systemd-analyze", "verify", str(unit)], capture_output=True,
                       text=True, timeout=120, check=False)
    assert r.returncode == 0 and r.stderr.strip() == "", r.stderr


def test_make_install_unit_and_config(tmp_path: Path) -> None:
    def install(*extra: str) -> None:
        r = subprocess.run(["make", "-s", "-C", str(ROOT), "install", f"DESTDIR={tmp_path}",
                            *extra], capture_output=True, text=True, timeout=300, check=False)
        assert r.returncode == 0, r.stderr

    install()
    unit = tmp_path / "usr/local/lib/systemd/system/imulogd.service"
    conf = tmp_path / "etc/imulog/imulogd.conf"
    assert unit.read_text() == UNIT.read_text()
    assert conf.read_text() == EXAMPLE.read_text()
    assert (tmp_path / "etc/imulog/imulogd.conf.example").is_file()
    conf.write_text("[acquisition]\nrate = 50\n")  # an edited config survives a reinstall
    install("PREFIX=/opt/imulog")
    assert conf.read_text() == "[acquisition]\nrate = 50\n"
    moved = (tmp_path / "opt/imulog/lib/systemd/system/imulogd.service").read_text()
    assert "ExecStart=/opt/imulog/bin/imulogd --config /etc/imulog/imulogd.conf" in moved
    # the shipped example is itself a valid configuration
    r = _run("--config", EXAMPLE, "--mode", "timer", "--out", f"{tmp_path}/", "--check-config",
             sim=False)
    assert r.returncode == 0, r.stderr


# ---- cross build ----

@pytest.mark.skipif(shutil.which("aarch64-linux-gnu-gcc") is None
                    or not Path("/usr/lib/aarch64-linux-gnu/pkgconfig/libgpiod.pc").exists(),
                    reason="no aarch64 cross compiler or libgpiod-dev:arm64")
def test_cross_build_aarch64() -> None:
    r = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"),
                        "CROSS_COMPILE=aarch64-linux-gnu-"],
                       capture_output=True, text=True, timeout=600, check=False)
    assert r.returncode == 0, r.stderr
    exe = ROOT / "firmware" / "build-aarch64" / "imulogd"
    assert not (ROOT / "firmware" / "build-aarch64" / "libimusim.so").exists()
    desc = subprocess.run(["file", str(exe)], capture_output=True, text=True, check=True).stdout
    assert "ARM aarch64" in desc
    assert FW.name == "build"  # the native build is untouched
