"""Segments of one recording read as one (format.md §4.1; imulog.segments)."""

import json

import pytest
import recwriter as W

from imulog import format as F
from imulog.cli import main
from imulog.reader import Recording, RecordingError
from imulog.segments import RecordingSet, open_set

RID = 0x00C0FFEE00000001
PERIOD = 5_000_000


def segment(index: int, seqs: range, *, last: bool, rid: int = RID, sensors=None,
            end_recorded: int | None = None) -> bytes:
    """One segment as the recorder writes it: samples of both sensors, then END (ROTATED for
    all but the last, with the totals so far)."""
    fid = rid if index == 0 else rid + 0x1000 * index
    w = W.Writer(sensors or [W.GYRO, W.ACCEL], minor=1, file_id=fid, recording_id=rid,
                 segment_index=index)
    for sid in (0, 1):
        w.add(1, [W.sample(sid, q, 5_000_000_000 + q * PERIOD, (q % 50, 1, 2)) for q in seqs])
    n = end_recorded if end_recorded is not None else seqs.stop
    stop = 0 if last else F.STOP_ROTATED
    w.add(4, [W.end(0, n, 0, 0, 9, 0, stop), W.end(1, n, 0, 0, 9, 0, stop)])
    return w.bytes()


@pytest.fixture
def seg_dir(tmp_path):
    d = tmp_path / "rec"
    d.mkdir()
    (d / "a-seg2.imlog").write_bytes(segment(2, range(200, 300), last=True))
    (d / "b-seg0.imlog").write_bytes(segment(0, range(0, 100), last=False))
    (d / "c-seg1.imlog").write_bytes(segment(1, range(100, 200), last=False))
    return d


def test_a_directory_is_one_recording_in_segment_order(seg_dir):
    with open_set(seg_dir) as r:
        assert isinstance(r, RecordingSet)
        assert [s.header.segment_index for s in r.segments] == [0, 1, 2]
        assert r.problems == [] and r.closed_cleanly
        seq = r.columns(0, ("seq", "t_ns"))["seq"]
        assert seq.tolist() == list(range(300))
        sm = r.summary("accel")
        assert (sm.samples, sm.seq_last) == (300, 299)
        assert r.ends()[0]["recorded"] == 300 and r.n_blocks == 9


def test_files_in_any_order_and_a_single_file_is_a_recording(seg_dir):
    files = sorted(seg_dir.iterdir(), reverse=True)
    r = open_set(files)
    assert [s.header.segment_index for s in r.segments] == [0, 1, 2]
    assert isinstance(open_set(files[0]), Recording)


def test_missing_segment_reported(seg_dir):
    (seg_dir / "c-seg1.imlog").unlink()
    r = open_set(seg_dir)
    kinds = [p.kind for p in r.problems]
    assert "segment_missing" in kinds and "segment_seq_gap" in kinds
    assert "[1]" in r.problems[kinds.index("segment_missing")].reason
    assert not r.closed_cleanly
    assert r.columns(1, ("seq",))["seq"].tolist() == list(range(100)) + list(range(200, 300))


def test_segment_cut_short_reported(tmp_path):
    w = W.Writer([W.GYRO, W.ACCEL], minor=1, file_id=RID, recording_id=RID)
    w.add(1, [W.sample(0, q, q, (0, 0, 0)) for q in range(10)])  # no END: killed
    (tmp_path / "s0.imlog").write_bytes(w.bytes())
    (tmp_path / "s1.imlog").write_bytes(segment(1, range(10, 20), last=True))
    r = open_set(tmp_path)
    assert [p.kind for p in r.problems] == ["segment_end"]  # the seqs do continue


@pytest.mark.parametrize(("other", "msg"), [
    (lambda: segment(1, range(100, 200), last=True, rid=RID + 1), "not the same recording"),
    (lambda: segment(1, range(100, 200), last=True, sensors=[W.GYRO]), "descriptors differ"),
    (lambda: segment(0, range(100, 200), last=True), "segment_index 0 again"),
    (lambda: W.simple_recording(n=10)[0], "has no segment ids"),
])
def test_files_that_do_not_belong_together_refused(tmp_path, other, msg):
    (tmp_path / "s0.imlog").write_bytes(segment(0, range(0, 100), last=False))
    (tmp_path / "s1.imlog").write_bytes(other())
    with pytest.raises(RecordingError, match=msg):
        open_set(tmp_path)


def test_cli_reads_a_set(seg_dir, capsys):
    files = [str(p) for p in sorted(seg_dir.iterdir())]
    assert main(["info", *files, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [s["samples"] for s in doc["sensors"]] == [300, 300]
    assert doc["closed_cleanly"] and doc["sensors"][0]["end"]["matches_counted"]
    assert main(["jitter", str(seg_dir), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sensors"][0]["samples"] == 300 and doc["sensors"][0]["dropped"] == 0
    assert main(["allan", str(seg_dir), "--json", "--taus", "0.01,0.02"]) == 0
    capsys.readouterr()
    assert main(["analyze", *files, "--json"]) == 0


def test_set_columns_with_limits_read_only_the_segments_needed(seg_dir, monkeypatch):
    s = open_set(seg_dir)
    full = {sid: s.columns(sid, ("seq", "t_ns", "raw")) for sid in (0, 1)}
    assert full[0]["seq"].tolist() == list(range(300))
    read = []
    orig = Recording.sensor_columns

    def counting(self, *a, **k):
        read.append(self.header.segment_index)
        return orig(self, *a, **k)

    monkeypatch.setattr(Recording, "sensor_columns", counting)
    heads = s.sensor_columns((0, 1), {"seq": None, "raw": None, "t_ns": 150})
    assert read == [0, 1, 2]
    for sid in (0, 1):
        assert heads[sid]["seq"].tolist() == full[sid]["seq"].tolist()
        assert (heads[sid]["raw"] == full[sid]["raw"]).all()
        assert heads[sid]["t_ns"].tolist() == full[sid]["t_ns"][:150].tolist()
    read.clear()
    first = s.sensor_columns((1,), ("seq", "t_ns"), limit=200)
    assert read == [0, 1]  # the third segment is not read
    assert first[1]["seq"].tolist() == list(range(200))
    assert s.columns(0, ("seq",), limit=0)["seq"].size == 0
    assert s.sensor_columns((), ("seq",)) == {}
