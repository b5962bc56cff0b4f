"""A plain eclipse-zenoh Python subscriber monitors a secured two-process run.

Runs `easc-zenoh launch --secure` and subscribes to `easc/cart/up/state` twice: as user
`monitor` (with the password the launch generated) and anonymously. The monitor decodes the
documented binary layout itself (struct + zlib.crc32, no easc code), sees the state of every
tick and the loop's ledger reaching exactly the budget the sequence sent; the anonymous peer
receives nothing.

Needs the `eclipse-zenoh` package and a built `easc-zenoh` binary (EASC_ZENOH_BIN, or
target/{debug,release}/ under CARGO_TARGET_DIR or the workspace); skipped otherwise.
"""

import json
import os
import shutil
import socket
import struct
import subprocess
import tempfile
import threading
import time
import zlib
from pathlib import Path

import pytest

zenoh = pytest.importorskip("zenoh", reason="eclipse-zenoh is not installed (pip install eclipse-zenoh)")

ROOT = Path(__file__).resolve().parents[3]


def find_binary():
    cands = []
    if os.environ.get("EASC_ZENOH_BIN"):
        cands.append(Path(os.environ["EASC_ZENOH_BIN"]))
    for base in [os.environ.get("CARGO_TARGET_DIR"), ROOT / "target", "/work/target-zenoh"]:
        if base:
            cands += [Path(base) / "release" / "easc-zenoh", Path(base) / "debug" / "easc-zenoh"]
    for c in cands:
        if c.is_file() and os.access(c, os.X_OK):
            return c
    return None


BIN = find_binary()
pytestmark = pytest.mark.skipif(BIN is None, reason="easc-zenoh binary not built (cargo build -p easc-zenoh)")

HEADER = struct.Struct("<2sBBBBHQQQ")  # magic, version, kind, dof, flags, length, epoch, seq, tick


def decode_up(b):
    """Decode a 1-DOF Up message per docs/distributed.md; raise on anything malformed."""
    assert len(b) == 180, len(b)
    magic, version, kind, dof, flags, length, epoch, seq, tick = HEADER.unpack_from(b, 0)
    assert (magic, version, kind, dof, length) == (b"ES", 3, 2, 1, 180)
    assert flags & 0x80 == 0, "a force/position loop"
    (crc,) = struct.unpack_from("<I", b, 176)
    assert crc == zlib.crc32(b[:176]), "bad CRC"
    down_epoch, applied = struct.unpack_from("<QQ", b, 32)
    x, x_law, v, f, e_kin, e_pot, e_tank, dh_ex, robot_e_kin = struct.unpack_from("<9d", b, 48)
    assert x_law == x  # the feedback of a force/position port is the position
    credited = int.from_bytes(b[120:136], "little", signed=True)
    debited = int.from_bytes(b[136:152], "little", signed=True)
    unpaid = int.from_bytes(b[152:168], "little", signed=True)
    assert unpaid >= 0
    rejected, ignored = struct.unpack_from("<II", b, 168)
    return dict(tick=tick, seq=seq, flags=flags, down_epoch=down_epoch,
                applied=applied if flags & 4 else None, x=x, v=v, f=f, e_tank=e_tank,
                credited=credited, debited=debited, rejected=rejected)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def open_session(port, user=None, password=None):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    if user:
        conf.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": password}))
    return zenoh.open(conf)


def test_zenoh_python_monitor_reads_state_anonymous_reads_nothing():
    out = Path(tempfile.mkdtemp(prefix="easc-zenoh-py-"))
    port = free_port()
    proc = subprocess.Popen(
        [str(BIN), "launch", "--paper", "ideal", "--duration", "2", "--secure", "--quiet",
         "--base-port", str(port), "--out", str(out)],
        stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    try:
        # launch names the folder of the credentials (the run's temporary folder) on stderr
        t0 = time.time()
        line = proc.stderr.readline()
        while "credentials in " not in line:
            assert line and time.time() - t0 < 20, "launch named no credentials"
            line = proc.stderr.readline()
        secrets = Path(line.split("credentials in ", 1)[1].split(" (moved to ", 1)[0])
        pw_file = secrets / "monitor.password"
        assert pw_file.exists()
        password = pw_file.read_text().strip()
        threading.Thread(target=proc.stderr.read, daemon=True).start()
        got, anon = [], []
        lock = threading.Lock()
        monitor = open_session(port, "monitor", password)
        anonymous = open_session(port)

        def on_state(sample):
            with lock:
                got.append(bytes(sample.payload.to_bytes()))

        def on_any(sample):
            with lock:
                anon.append(str(sample.key_expr))

        sub = monitor.declare_subscriber("easc/cart/up/state", on_state)
        sub_anon = anonymous.declare_subscriber("easc/**", on_any)
        assert proc.wait(timeout=90) == 0, "launch failed"
        time.sleep(0.2)
        sub.undeclare()
        sub_anon.undeclare()
        monitor.close()
        anonymous.close()
    finally:
        if proc.poll() is None:
            proc.kill()
    summary = json.loads((out / "summary.json").read_text())
    d = summary["distributed"]
    states = [decode_up(b) for b in got]
    assert len(states) > 1000, len(states)  # 2001 ticks at 1 kHz, joined a little late
    ticks = [s["tick"] for s in states]
    assert ticks == sorted(ticks) and len(set(ticks)) == len(ticks)
    ours = [s for s in states if s["down_epoch"] == d["epoch"]]
    assert ours, "no state of the sequence's session"
    # the ledger as the monitor sees it: monotone, never above what the sequence sent, and
    # exactly equal at the end
    sent = int(d["sent_credit_aj"])
    cred = [s["credited"] for s in ours]
    assert cred == sorted(cred) and max(cred) <= sent
    assert cred[-1] == sent
    assert all(s["rejected"] == 0 for s in states)
    # the robot moved to the goal (1 m)
    assert abs(ours[-1]["x"] - 1.0) < 0.01
    assert anon == [], f"the anonymous peer received {len(anon)} messages"
    shutil.rmtree(out, ignore_errors=True)
