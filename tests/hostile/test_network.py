"""Network trust, driven through the real binaries: forged messages built byte by byte per the
documented wire layout (docs/distributed.md: struct + zlib.crc32, no easc code), sent by a
plain eclipse-zenoh peer to the nodes of an unauthenticated (loopback) run.

Each case ends with exit 0 and the energy figures of an undisturbed run, or a one-line error
and exit 1; every forged message is counted by kind in the nodes' reports.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import threading
import time
import zlib
from pathlib import Path

import pytest

from conftest import EXAMPLES, assert_clean, run

zenoh = pytest.importorskip("zenoh", reason="eclipse-zenoh is not installed")

HEADER = struct.Struct("<2sBBBBHQQQ")  # magic, version, kind, dof, flags, length, epoch, seq, tick
J = 10**18  # attojoules


def i128(v: int) -> bytes:
    return v.to_bytes(16, "little", signed=True)


def down(epoch: int, seq: int, setpoint: float, budget: float, credit_total: int) -> bytes:
    """A 1-DOF Down message (84 bytes, wire version 3, force/position)."""
    b = HEADER.pack(b"ES", 3, 1, 1, 0, 84, epoch, seq, seq)
    b += struct.pack("<dd", setpoint, budget) + i128(credit_total) + i128(0)
    return b + struct.pack("<I", zlib.crc32(b))


def up(epoch: int, seq: int, x: float, e_tank: float) -> bytes:
    """A 1-DOF Up message (180 bytes, wire version 3, force/position): a loop that is not
    idle, at x (its law's position too), with e_tank and nothing withheld unpaid."""
    b = HEADER.pack(b"ES", 3, 2, 1, 0, 180, epoch, seq, seq)
    b += struct.pack("<QQ", 0, 0) + struct.pack("<9d", x, x, 0.0, 0.0, 0.0, 0.0, e_tank, 0.0, 0.0)
    b += i128(0) + i128(0) + i128(0) + struct.pack("<II", 0, 0)
    return b + struct.pack("<I", zlib.crc32(b))


def decode_up(b: bytes) -> dict:
    assert len(b) == 180 and zlib.crc32(b[:176]) == struct.unpack_from("<I", b, 176)[0]
    _, _, _, _, flags, _, epoch, seq, tick = HEADER.unpack_from(b, 0)
    down_epoch, _ = struct.unpack_from("<QQ", b, 32)
    return dict(epoch=epoch, down_epoch=down_epoch, flags=flags)


def free_ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def peer(*ports: int):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{p}" for p in ports]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def easc_cmd() -> str:
    from conftest import EASC

    if not EASC:
        pytest.skip("no easc command")
    return EASC


def figures(out: Path) -> tuple[dict, dict, dict]:
    summary = json.loads((out / "summary.json").read_text())
    return summary, summary["distributed"], json.loads((out / "loop.json").read_text())


def test_the_issues_rogue_session_and_forged_reports_change_nothing(tmp_path):
    """The issue's example: a new session id 2^64-2, sequence 2^40-1 and a matching running
    total (1.1e12 J) sent to the loop mid-run, and forged state reports (robot 0.3 m short,
    empty tank) sent to the sequence node. The run must end as an undisturbed one."""
    exe = easc_cmd()
    # undisturbed reference
    ref = tmp_path / "ref"
    assert_clean(run(["launch", "--paper", "ideal", "--duration", "2", "--quiet", "--out", ref]), (0,))
    ref_summary, ref_d, ref_loop = figures(ref)

    port = free_ports(1)[0]
    out = tmp_path / "attacked"
    proc = subprocess.Popen(
        [exe, "launch", "--paper", "ideal", "--duration", "2", "--quiet", "--base-port", str(port),
         "--out", str(out)],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    sent = 0
    try:
        session = peer(port, port + 1)
        following = threading.Event()

        def on_state(sample):
            s = decode_up(bytes(sample.payload.to_bytes()))
            if s["down_epoch"] != 0 and s["epoch"] != 77:
                following.set()

        sub = session.declare_subscriber("easc/cart/up/state", on_state)
        # the forged reports go to the sequence node: wait until its own setpoints reach this
        # session too (the link to it is up), not only the loop's state
        linked = threading.Event()
        sub_down = session.declare_subscriber("easc/cart/down/setpoint", lambda _s: linked.set())
        assert following.wait(30), "the run never started"
        assert linked.wait(30), "no setpoint from the sequence node reached this session"
        seq0 = 2**40 - 1
        for i in range(100):  # within about 0.3 s of a 2 s plan
            seq = seq0 + i
            session.put("easc/cart/down/setpoint", down(2**64 - 2, seq, 5.0, 1.0, (seq + 1) * J))
            session.put("easc/cart/up/state", up(77, i, 0.7, 0.0))
            sent += 1
            time.sleep(0.002)
        stdout, stderr = proc.communicate(timeout=90)
        sub.undeclare()
        sub_down.undeclare()
        session.close()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    summary, d, lp = figures(out)
    # nothing forged was followed or credited; every forged message counted by kind
    assert lp["sessions_followed"] == 1 and lp["epoch"] == d["epoch"]
    assert lp["rejected"]["session_busy"] == sent, lp["rejected"]
    assert lp["rejected"]["total"] == sent
    assert int(lp["lifetime_credit_aj"]) == int(d["sent_credit_aj"])
    assert d["credited_equals_sent"] is True
    assert d["rejected_reports_by_kind"]["session_busy"] == sent
    assert d["loop_sessions_followed"] == 1
    # the energy figures of the undisturbed run (the same quanta: bit for bit when no tick of
    # either run was delayed, else within a tick's worth)
    delayed = d["late_reports"] + ref_d["late_reports"]
    tol = 1e-12 if delayed == 0 else 0.01 * delayed
    assert abs(lp["tank"]["level_J"] - ref_loop["tank"]["level_J"]) <= tol
    for name in ("final_position_error_m", "budget_sent_J", "energy_exchanged_J"):
        assert abs(summary["figures"][name] - ref_summary["figures"][name]) <= tol + 1e-3 * delayed, name
    # and they are the paper's, not the forger's (final error ~0, not 0.3 m)
    assert summary["figures"]["final_position_error_m"] < 0.05


def test_a_rogue_at_an_idle_loop_gets_at_most_the_opening_credit_line(tmp_path):
    """Before any sequence node, one forged message opens a session: it is credited at most
    the per-tick limit (1 J by default) times 1 + 8 ticks, not the 1.1e12 J it declares."""
    port = free_ports(1)[0]
    report = tmp_path / "loop.json"
    proc = subprocess.Popen(
        [easc_cmd(), "serve", "loop", "--paper", "ideal", "--listen", f"tcp/127.0.0.1:{port}",
         "--max-seconds", "2", "--wait-timeout-s", "0", "--quiet", "--report", str(report)],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        time.sleep(0.5)
        session = peer(port)
        time.sleep(0.3)
        seq = 2**40 - 1
        for i in range(5):  # the first opens the session, the rest are its next messages
            session.put("easc/cart/down/setpoint", down(2**64 - 2, seq + i, 5.0, 1.0, (seq + i + 1) * J))
            time.sleep(0.001)
        _, stderr = proc.communicate(timeout=30)
        session.close()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    lp = json.loads(report.read_text())
    credited = int(lp["lifetime_credit_aj"])
    assert lp["sessions_followed"] == 1
    # accepted 1..5 messages within a few ticks: at most (ticks followed + 1 + 8) J, and the
    # watchdog (50 ms) stops the release of the rest
    assert 0 < credited <= (60 + 1 + 8) * J, credited
    assert int(lp["withheld_credit_aj"]) > 10**11 * J
    assert lp["tank"]["level_J"] <= 1.0 + credited / J


@pytest.mark.parametrize("role,flag", [("loop", "--listen"), ("sequence", "--connect")])
@pytest.mark.parametrize("endpoint", ["tcp/0.0.0.0:7499", "tcp/10.255.255.1:7499", "tcp/[::]:7499"])
def test_unauthenticated_endpoints_off_loopback_are_refused(role, flag, endpoint):
    proc = run(["serve", role, "--paper", "ideal", flag, endpoint, "--quiet"], timeout=30)
    assert_clean(proc, (1,))
    assert "endpoint" in proc.stderr and endpoint in proc.stderr and "--insecure" in proc.stderr


def test_serve_loop_says_what_it_waits_for_and_times_out(tmp_path):
    port = free_ports(1)[0]
    t0 = time.time()
    proc = run(["serve", "loop", "--paper", "ideal", "--listen", f"tcp/127.0.0.1:{port}",
                "--wait-timeout-s", "1"], timeout=30)
    assert_clean(proc, (1,))
    assert "waiting for setpoints on easc/cart/down/setpoint" in proc.stderr
    assert "timeout" in proc.stderr and "sequence node" in proc.stderr
    assert time.time() - t0 < 15


def test_serve_sequence_says_what_it_waits_for_and_times_out():
    port = free_ports(1)[0]
    proc = run(["serve", "sequence", "--paper", "ideal", "--connect", f"tcp/127.0.0.1:{port}",
                "--listen", "tcp/127.0.0.1:0", "--start-timeout-s", "1"], timeout=30)
    assert_clean(proc, (1,))
    assert "waiting for the loop's state on easc/cart/up/state" in proc.stderr
    assert "timeout" in proc.stderr


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signals_make_both_nodes_write_their_reports(tmp_path, sig):
    """Mid-run, the sequence node is stopped by a signal: it ends the plan (the loop exits on
    it and writes its report) and writes what it ran, saying it was interrupted."""
    exe = easc_cmd()
    port = free_ports(1)[0]
    ep = f"tcp/127.0.0.1:{port}"
    lr, out = tmp_path / "loop.json", tmp_path / "seq"
    lp = subprocess.Popen([exe, "serve", "loop", "--paper", "ideal", "--listen", ep, "--exit-on-end",
                           "--max-seconds", "60", "--quiet", "--report", str(lr)],
                          stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    sp = subprocess.Popen([exe, "serve", "sequence", "--paper", "ideal", "--connect", ep, "--listen",
                           "tcp/127.0.0.1:0", "--quiet", "--out", str(out)],
                          stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(2.0)
        sp.send_signal(sig)
        _, serr = sp.communicate(timeout=30)
        _, lerr = lp.communicate(timeout=30)
    finally:
        for p in (sp, lp):
            if p.poll() is None:
                p.kill()
    assert sp.returncode == 1 and "interrupted" in serr, serr
    assert lp.returncode == 0, lerr
    d = json.loads((out / "summary.json").read_text())["distributed"]
    assert d["interrupted"] is True
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert 100 < len(rows) - 1 < 7001  # what ran before the signal, not the whole plan
    loop = json.loads(lr.read_text())
    assert loop["ended"] is True
    # the loop credited exactly what the interrupted sequence sent
    assert int(loop["lifetime_credit_aj"]) == int(d["sent_credit_aj"])
    # the loop itself, stopped by a signal, writes its report too
    port = free_ports(1)[0]
    lr2 = tmp_path / "loop2.json"
    lp = subprocess.Popen([exe, "serve", "loop", "--paper", "ideal", "--listen", f"tcp/127.0.0.1:{port}",
                           "--quiet", "--report", str(lr2)], stdin=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    lp.send_signal(sig)
    _, lerr = lp.communicate(timeout=30)
    assert lp.returncode == 1 and "interrupted" in lerr, lerr
    assert json.loads(lr2.read_text())["interrupted"] is True


def test_planar_example_is_servable_and_a_missing_zenoh_file_is_named(tmp_path):
    # shipped with its Zenoh file: launches
    out = tmp_path / "planar"
    proc = run(["launch", EXAMPLES / "planar-2dof-wall.yaml", "--duration", "0.3", "--quiet",
                "--out", out], timeout=90)
    assert_clean(proc, (0,))
    assert json.loads((out / "summary.json").read_text())["distributed"]["credited_equals_sent"]
    # the same model without the file next to it: a one-line error naming the file
    model = tmp_path / "planar.yaml"
    shutil.copy(EXAMPLES / "planar-2dof-wall.yaml", model)
    proc = run(["serve", "loop", model, "--listen", f"tcp/127.0.0.1:{free_ports(1)[0]}",
                "--wait-timeout-s", "1"], timeout=30)
    assert_clean(proc, (1,))
    assert str(tmp_path / "zenoh.json5") in proc.stderr, proc.stderr


def test_launch_starts_itself_not_the_easc_on_path(tmp_path):
    """A different `easc` first on PATH (here one that leaves a mark and fails) is not used."""
    fake = tmp_path / "bin"
    fake.mkdir()
    mark = tmp_path / "fake-was-run"
    (fake / "easc").write_text(f"#!/bin/sh\ntouch {mark}\nexit 1\n")
    (fake / "easc").chmod(0o755)
    env = {**os.environ, "PATH": f"{fake}:{os.environ.get('PATH', '')}"}
    env.pop("EASC_EXE", None)
    out = tmp_path / "out"
    proc = run(["launch", "--paper", "ideal", "--duration", "0.3", "--quiet", "--out", out],
               timeout=90, env=env)
    assert_clean(proc, (0,))
    assert not mark.exists()
    assert json.loads((out / "summary.json").read_text())["distributed"]["credited_equals_sent"]
