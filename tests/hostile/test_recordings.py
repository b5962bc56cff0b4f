"""Recordings that survive faults (issue 9, class 4) and two command-line promises (class 5).

Recordings cut by kill -9, SIGINT/SIGTERM, a full disk (RLIMIT_FSIZE) or truncation, and
recordings with flipped bits or forged lengths, go through `easc log summary`, `easc log export`
and `easc replay`. Each ends with exit 0 and the right content, exit 1 with the recovered part
(a cut file: documented in docs/recording.md) or exit 2 with an error naming the file and the
byte offset; never 101/134/139. The expected tick counts come from the Python `mcap` reader.
"""

from __future__ import annotations

import io
import json
import random
import resource
import signal
import subprocess
import time
from pathlib import Path

import pytest

from conftest import EXAMPLES, assert_clean, run

mcap_reader = pytest.importorskip("mcap.reader")
from mcap.stream_reader import StreamReader  # noqa: E402

MODEL = EXAMPLES / "paper-ideal.yaml"


def summary(path: Path, *extra: str) -> tuple[subprocess.CompletedProcess, dict | None]:
    p = run(["log", "summary", path, "--json", *extra])
    assert_clean(p)
    return p, (json.loads(p.stdout) if p.returncode in (0, 1) else None)


def replay(path: Path) -> tuple[subprocess.CompletedProcess, dict | None]:
    p = run(["replay", path, "--json"])
    assert_clean(p)
    v = json.loads(p.stdout) if p.returncode in (0, 1) else None
    if v is not None:
        # the verdict printed and the exit code always agree
        assert v["exit_code"] == p.returncode, v
        assert (v["verdict"] == "EXACT") == (p.returncode == 0), v
    return p, v


def export_rows(path: Path, tmp: Path) -> tuple[int, int | None]:
    out = tmp / "x.csv"
    out.unlink(missing_ok=True)
    p = run(["log", "export", path, "--csv", out])
    assert_clean(p)
    if p.returncode == 2:
        return 2, None
    return p.returncode, len(out.read_text().splitlines()) - 1


def ticks_per_chunk(data: bytes) -> list[tuple[int, int, int]]:
    """(start, end, loop ticks) of each chunk, read with the Python `mcap` package."""
    s = mcap_reader.make_reader(io.BytesIO(data)).get_summary()
    e_tank = next(c.id for c in s.channels.values() if c.topic == "/easc/energy")
    out = []
    for ci in s.chunk_indexes:
        end = ci.chunk_start_offset + ci.chunk_length
        rec = next(StreamReader(io.BytesIO(data[ci.chunk_start_offset:end]), skip_magic=True, emit_chunks=True).records)
        n = sum(1 for r in mcap_reader.breakup_chunk(rec) if getattr(r, "channel_id", None) == e_tank and hasattr(r, "sequence"))
        out.append((ci.chunk_start_offset, end, n))
    return out


@pytest.fixture(scope="module")
def sim_recording(tmp_path_factory, easc_bin) -> tuple[Path, bytes]:
    d = tmp_path_factory.mktemp("sim")
    path = d / "sim.mcap"
    p = run(["run", MODEL, "--record", path, "--out", d / "out"])
    assert_clean(p, allowed=(0,))
    return path, path.read_bytes()


def start_realtime(tmp: Path, *extra: str, duration: str = "20", preexec=None) -> subprocess.Popen:
    from conftest import EASC

    return subprocess.Popen(
        [EASC or "easc", "run", str(MODEL), "--realtime", "--duration", duration,
         "--record", str(tmp / "rt.mcap"), "--out", str(tmp / "out"), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=preexec,
    )


def wait_for_chunks(path: Path, size: int = 50_000, timeout: float = 10) -> None:
    t = time.time()
    while time.time() - t < timeout:
        if path.exists() and path.stat().st_size > size:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path} did not grow")


@pytest.mark.parametrize("sig,name", [(signal.SIGINT, "SIGINT"), (signal.SIGTERM, "SIGTERM")])
def test_a_signal_finalizes_the_recording_and_the_report(tmp_path, easc_bin, sig, name):
    proc = start_realtime(tmp_path)
    wait_for_chunks(tmp_path / "rt.mcap")
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 1, err
    assert f"interrupted by {name}" in err
    rec = tmp_path / "rt.mcap"
    p, s = summary(rec)
    assert p.returncode == 0, p.stderr
    assert s["integrity"]["complete"] and s["integrity"]["data_crc_verified"]
    at = s["interrupted"]["at_tick"]
    assert s["interrupted"]["signal"] == name and 0 < at < 20_001
    assert s["run_end"]["ended"] == "interrupted"
    # every tick the run executed is recorded: run + skipped = the ticks before the stop
    assert s["loop_ticks_recorded"] == s["stats"]["loop"]["ticks_run"]
    assert s["stats"]["loop"]["ticks_run"] + s["stats"]["loop"]["ticks_skipped"] == at
    assert s["last_tick"] == at - 1
    report = json.loads((tmp_path / "out" / "realtime.json").read_text())
    assert report["interrupted"]["signal"] == name and report["interrupted"]["at_tick"] == at
    p, v = replay(rec)
    assert p.returncode == 0 and v["verdict"] == "EXACT" and v["ticks"] == s["loop_ticks_recorded"]
    # the Python `mcap` reader opens the finalized file: same message counts, the run-end metadata
    with open(rec, "rb") as f:
        r = mcap_reader.make_reader(f)
        n = sum(1 for _, c, _ in r.iter_messages(topics=["/easc/energy"]))
        md = {m.name: m.metadata for m in r.iter_metadata()}
    assert n == s["loop_ticks_recorded"] and md["easc.run_end"]["signal"] == name
    assert export_rows(rec, tmp_path) == (0, s["loop_ticks_recorded"])


def test_kill_9_keeps_every_flushed_chunk(tmp_path, easc_bin):
    proc = start_realtime(tmp_path)
    wait_for_chunks(tmp_path / "rt.mcap", size=150_000)
    proc.kill()
    proc.wait(timeout=10)
    rec = tmp_path / "rt.mcap"
    data = rec.read_bytes()
    p, s = summary(rec)
    assert p.returncode == 1 and "cut at byte offset" in p.stderr
    it = s["integrity"]
    assert not it["complete"] and it["chunks"] >= 2 and it["file_bytes"] == len(data)
    assert it["cut_at_offset"] + it["bytes_lost"] == len(data)
    n = s["loop_ticks_recorded"]
    assert n > 0 and s["unaccounted_gap_at_row"] is None
    assert export_rows(rec, tmp_path) == (1, n)
    p, v = replay(rec)
    # the recovered ticks replay bit for bit; the verdict says the recording is incomplete
    assert p.returncode == 1 and v["verdict"] == "INCOMPLETE"
    assert v["ticks"] == n and v["e_tank_bit_exact_ticks"] == n and v["dh_ex_bit_exact_ticks"] == n


def test_truncation_recovers_exactly_the_complete_chunks(tmp_path, sim_recording):
    path, data = sim_recording
    chunks = ticks_per_chunk(data)
    assert len(chunks) >= 2
    total = sum(c[2] for c in chunks)
    # the footer (the 29 bytes before the closing magic) says where the summary starts
    summary_start = int.from_bytes(data[-37 + 9:-37 + 17], "little")
    assert data[-37] == 0x02 and summary_start > chunks[-1][1]
    cut = tmp_path / "cut.mcap"
    points = sorted({c[1] for c in chunks} | {(c[0] + c[1]) // 2 for c in chunks} | {c[0] + 1 for c in chunks}
                    | {len(data) - 1, len(data) - 9, 5, 12})
    for at in points:
        cut.write_bytes(data[:at])
        whole = [c for c in chunks if c[1] <= at]
        p, s = summary(cut)
        if at >= summary_start:
            # only the summary section (indexes) is cut: all data present, a warning, exit 0
            assert p.returncode == 0 and "summary section (indexes) was cut" in p.stderr, p.stderr
            assert s["loop_ticks_recorded"] == total and s["integrity"]["data_complete"]
            assert replay(cut)[1]["verdict"] == "EXACT"
            continue
        if not whole:
            assert p.returncode == 2 and "cut.mcap" in p.stderr and "byte offset" in p.stderr, p.stderr
            continue
        assert p.returncode == 1, (at, p.stderr)
        assert "cut at byte offset" in p.stderr
        expect = sum(c[2] for c in whole)
        assert s["loop_ticks_recorded"] == expect, at
        assert s["integrity"]["chunks"] == len(whole)
        assert s["integrity"]["bytes_lost"] == at - s["integrity"]["cut_at_offset"]
        assert export_rows(cut, tmp_path) == (1, expect)
        p, v = replay(cut)
        assert p.returncode == 1 and v["verdict"] == "INCOMPLETE" and v["ticks"] == expect
        assert v["e_tank_bit_exact_ticks"] == expect
    p, s = summary(path)
    assert p.returncode == 0 and s["loop_ticks_recorded"] == total


def test_flipped_bits_are_refused_with_the_offset(tmp_path, sim_recording):
    _, data = sim_recording
    rng = random.Random(9)
    bad = tmp_path / "flipped.mcap"
    for _ in range(60):
        b = bytearray(data)
        i = rng.randrange(len(b))
        b[i] ^= 1 << rng.randrange(8)
        bad.write_bytes(bytes(b))
        # every byte of a complete file is under a CRC (data section, chunks, summary)
        p, _ = summary(bad)
        assert p.returncode == 2, (i, p.stdout[:300])
        assert "flipped.mcap" in p.stderr and "byte offset" in p.stderr, (i, p.stderr)
        p, _ = replay(bad)
        assert p.returncode == 2, i
        assert export_rows(bad, tmp_path)[0] == 2


def test_forged_lengths_and_oversized_files_are_refused(tmp_path, sim_recording):
    _, data = sim_recording
    chunks = ticks_per_chunk(data)
    start = chunks[0][0]
    bad = tmp_path / "forged.mcap"
    for value in (5_800_000_000_000_000_000, 2**64 - 1, len(data)):
        b = bytearray(data)
        b[start + 1:start + 9] = value.to_bytes(8, "little")
        bad.write_bytes(bytes(b))
        for cmd in (["log", "summary", bad], ["replay", bad], ["log", "export", bad, "--csv", tmp_path / "f.csv"]):
            p = run(cmd)
            assert_clean(p, allowed=(2,))
            assert f"byte offset {start}" in p.stderr and f"declares {value} bytes" in p.stderr, p.stderr
    # a read limit: a larger file is refused naming it; /dev/zero is not read at all
    p = run(["log", "summary", bad, "--max-bytes", "1000"])
    assert_clean(p, allowed=(2,))
    assert "limit of 1000 bytes" in p.stderr
    p = run(["log", "summary", "/dev/zero"], timeout=10)
    assert_clean(p, allowed=(2,))
    assert "no MCAP magic at byte offset 0" in p.stderr


def _fsize(limit: int):
    def f():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return f


def test_a_full_disk_names_the_file_and_keeps_what_was_written(tmp_path, easc_bin):
    proc = start_realtime(tmp_path, duration="3", preexec=_fsize(200_000))
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    assert "recording failed" in err and "rt.mcap" in err and "File too large" in err
    report = json.loads((tmp_path / "out" / "realtime.json").read_text())
    assert "File too large" in report["recording_error"]
    rec = tmp_path / "rt.mcap"
    assert rec.stat().st_size <= 200_000
    p, s = summary(rec)
    assert p.returncode == 1 and s["loop_ticks_recorded"] > 0 and s["unaccounted_gap_at_row"] is None
    p, v = replay(rec)
    assert p.returncode == 1 and v["verdict"] == "INCOMPLETE"
    assert v["e_tank_bit_exact_ticks"] == v["ticks"] == s["loop_ticks_recorded"]
    # the simulation path: exit 2 naming the file, the prefix readable
    sim = tmp_path / "sim.mcap"
    p = subprocess.run([easc_bin, "run", str(MODEL), "--record", str(sim), "--out", str(tmp_path / "o2")],
                       capture_output=True, text=True, preexec_fn=_fsize(400_000), timeout=60)
    assert_clean(p, allowed=(2,))
    assert "sim.mcap" in p.stderr and "File too large" in p.stderr
    p, s = summary(sim)
    assert p.returncode == 1 and s["loop_ticks_recorded"] > 0


def test_a_really_full_disk_keeps_what_was_written(tmp_path, easc_bin):
    """ENOSPC on a 256 KiB tmpfs (needs root to mount; the RLIMIT_FSIZE case above runs anywhere)."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        p = run(["run", MODEL, "--realtime", "--duration", "3", "--record", mnt / "rt.mcap", "--out", tmp_path / "out"])
        assert_clean(p, allowed=(1,))
        assert "No space left on device" in p.stderr and "rt.mcap" in p.stderr
        p, s = summary(mnt / "rt.mcap")
        assert p.returncode == 1 and s["loop_ticks_recorded"] > 0 and s["integrity"]["chunks"] >= 2
        p, v = replay(mnt / "rt.mcap")
        assert v["verdict"] == "INCOMPLETE" and v["e_tank_bit_exact_ticks"] == v["ticks"] == s["loop_ticks_recorded"]
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


@pytest.mark.parametrize("prio", ["100", "1", "0", "-5"])
def test_fifo_priorities_outside_the_range_are_refused(tmp_path, easc_bin, prio):
    p = run(["run", MODEL, "--realtime", "--duration", "0.2", f"--fifo={prio}", "--out", tmp_path / "o"])
    assert_clean(p, allowed=(2,))
    assert "--fifo" in p.stderr and "2..=99" in p.stderr, p.stderr


def test_a_granted_fifo_priority_is_applied_to_both_layers(tmp_path, easc_bin):
    p = run(["run", MODEL, "--realtime", "--duration", "0.3", "--fifo", "50", "--out", tmp_path / "o"])
    assert_clean(p)
    if p.returncode == 2:
        # not permitted here (no CAP_SYS_NICE / RLIMIT_RTPRIO): refused up front, naming why
        assert "--fifo" in p.stderr and "refused" in p.stderr, p.stderr
        return
    rt = json.loads((tmp_path / "o" / "realtime.json").read_text())["rt"]
    assert rt["loop_priority"] == "applied (SCHED_FIFO 50)"
    assert rt["sequence_priority"] == "applied (SCHED_FIFO 49)"


def test_replay_text_says_exact_only_when_it_exits_0(tmp_path, sim_recording):
    path, data = sim_recording
    cut = tmp_path / "c.mcap"
    cut.write_bytes(data[: len(data) * 3 // 4])
    for f, code in ((path, 0), (cut, 1)):
        p = run(["replay", f])
        assert_clean(p)
        assert p.returncode == code
        assert ("— EXACT:" in p.stdout) == (code == 0), p.stdout
        assert ("— INCOMPLETE:" in p.stdout) == (code == 1), p.stdout


@pytest.mark.parametrize("sig,name", [(signal.SIGINT, "SIGINT"), (signal.SIGTERM, "SIGTERM")])
def test_a_signal_finalizes_a_simulated_recording(tmp_path, easc_bin, sig, name):
    """`easc run --record` without --realtime streams its recording: a signal mid-run ends it
    with a complete file (footer, statistics) that says where it stopped, and exit 1."""
    model = tmp_path / "long.yaml"
    lines = (EXAMPLES / "paper-ideal.yaml").read_text().splitlines()
    lines = [("duration: 2000 s" if ln.startswith("duration:") else ln) for ln in lines]
    model.write_text("\n".join(lines) + "\n")
    rec = tmp_path / "sim.mcap"
    proc = subprocess.Popen([easc_bin, "run", str(model), "--record", str(rec), "-o", str(tmp_path / "o")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_chunks(rec)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert_clean(subprocess.CompletedProcess(proc.args, proc.returncode, out, err), allowed=(1,))
    assert f"interrupted by {name}" in err
    p, info = summary(rec)
    assert_clean(p, allowed=(0,))  # a finalized file: nothing lost
    assert info["interrupted"]["signal"] == name
    ticks = info["interrupted"]["at_tick"]
    assert 0 < ticks < 2_000_001
    # the independent reader sees the file whole, and one /easc/energy message per tick run
    from mcap.reader import make_reader
    with open(rec, "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        chans = {c.id: c.topic for c in s.channels.values()}
        counts = {chans[k]: v for k, v in s.statistics.channel_message_counts.items()}
        assert counts["/easc/energy"] == ticks
        ends = [m.metadata for m in r.iter_metadata() if m.name == "easc.run_end"]
    assert ends and ends[0]["ended"] == "interrupted" and ends[0]["signal"] == name
