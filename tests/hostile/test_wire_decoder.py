"""easc.wire, the pure-Python decoder of the wire messages, against bytes the Rust encoder
produced and against forged ones.

`data/wire_vectors.json` is written and checked by `crates/easc-zenoh/tests/wire_vectors.rs`
(the Rust encoder's bytes for fixed messages of both ports, 1 to 12 DOF, every flag, totals
above 2^64 aJ). Each vector must decode to its fields bit for bit; every forgery must be
refused with the Rust error's kind, and the error must name the field or byte offset.
"""

from __future__ import annotations

import importlib.util
import json
import struct
import sys
import zlib

import pytest

from conftest import ROOT

_spec = importlib.util.spec_from_file_location("easc_wire_under_test", ROOT / "python" / "easc" / "wire.py")
wire = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = wire  # dataclasses look their module up
_spec.loader.exec_module(wire)

VECTORS = json.loads((ROOT / "tests" / "hostile" / "data" / "wire_vectors.json").read_text())["vectors"]


def bits(x: float) -> str:
    return f"{struct.unpack('<Q', struct.pack('<d', x))[0]:016x}"


def expected_value(name, v):
    if name.endswith("_aj"):
        return int(v)
    return v


@pytest.mark.parametrize("vec", VECTORS, ids=[f"{v['kind']}-{i}" for i, v in enumerate(VECTORS)])
def test_rust_encoded_messages_decode_to_their_fields(vec):
    b = bytes.fromhex(vec["hex"])
    m = wire.decode(b)
    assert type(m).__name__ == {"down": "Down", "up": "Up"}[vec["kind"]]
    fields = vec["fields"]
    # the dataclass has exactly the Rust field names
    assert set(m.__dataclass_fields__) == set(fields)
    for name, want in fields.items():
        got = getattr(m, name)
        if isinstance(want, list):  # floats as bits (a scalar as a list of one)
            values = got if isinstance(got, tuple) else (got,)
            assert [bits(x) for x in values] == want, name
        else:
            assert got == expected_value(name, want), name
    dof = len(m.setpoint if vec["kind"] == "down" else m.position)
    assert len(b) == (wire.down_len(dof) if vec["kind"] == "down" else wire.up_len(dof))
    # the kind-specific decoders agree, with the right DOF and port
    same = (wire.decode_down if vec["kind"] == "down" else wire.decode_up)(b, dof=dof, port=m.port)
    assert same == m


def test_the_vectors_cover_both_ports_and_flags():
    ms = [wire.decode(bytes.fromhex(v["hex"])) for v in VECTORS]
    assert {m.port for m in ms} == {wire.FORCE_POSITION, wire.VELOCITY_MOMENTUM}
    downs = [m for m in ms if isinstance(m, wire.Down)]
    ups = [m for m in ms if isinstance(m, wire.Up)]
    assert any(d.end for d in downs) and any(d.in_window for d in downs)
    assert any(u.applied_seq is None for u in ups) and any(u.applied_seq is not None for u in ups)
    assert any(u.watchdog and u.idle for u in ups)
    assert max(d.credit_total_aj for d in downs) > 2**64  # beyond a 64-bit integer
    assert max(u.unpaid_aj for u in ups) > 2**64 and min(u.unpaid_aj for u in ups) > 0
    assert {len(d.setpoint) for d in downs} >= {1, 2, 12}


def reseal(b: bytearray) -> bytes:
    """Recompute the CRC-32 after a forgery, so the check after it is the one that fires."""
    struct.pack_into("<I", b, len(b) - 4, zlib.crc32(bytes(b[:-4])))
    return bytes(b)


UP1 = bytes.fromhex(next(v["hex"] for v in VECTORS if v["kind"] == "up" and len(v["fields"]["position"]) == 1))
DOWN1 = bytes.fromhex(next(v["hex"] for v in VECTORS if v["kind"] == "down" and len(v["fields"]["setpoint"]) == 1))


def forged(base, offset=None, value=None, fmt="<B", reseal_crc=True, cut=None, extend=None):
    b = bytearray(base)
    if offset is not None:
        struct.pack_into(fmt, b, offset, value)
    if cut is not None:
        b = b[:cut]
    if extend is not None:
        b += extend
    return reseal(b) if reseal_crc and cut is None and extend is None else bytes(b)


CASES = [
    # (name, bytes, kind of error, text the message must contain)
    ("empty", b"", "truncated", "header"),
    ("header only", UP1[:20], "truncated", "20 bytes"),
    ("oversized", UP1 + bytes(1000), "oversized", "at most"),
    ("magic", forged(UP1, 0, b"XS", "<2s"), "bad_magic", "bytes 0..2"),
    ("version 1", forged(UP1, 2, 1), "unsupported_version", "version 1, expected 3"),
    ("version 2 (no unpaid_aj)", forged(UP1, 2, 2), "unsupported_version", "version 2, expected 3"),
    ("version 4", forged(DOWN1, 2, 4), "unsupported_version", "version 4"),
    ("kind 9", forged(UP1, 3, 9), "wrong_kind", "kind 9"),
    ("dof 0", forged(UP1, 4, 0), "dof_mismatch", "0 DOF"),
    ("dof 13", forged(UP1, 4, 13), "dof_mismatch", "13 DOF"),
    ("dof 2 in a 1-DOF body", forged(UP1, 4, 2), "length_mismatch", "length field"),
    ("undefined up flag", forged(UP1, 5, 0x08), "unknown_flags", "byte 5"),
    ("down flag 4", forged(DOWN1, 5, 0x04), "unknown_flags", "byte 5"),
    ("length field", forged(UP1, 6, 100, "<H"), "length_mismatch", "100"),
    ("truncated body", forged(UP1, cut=176), "truncated", "176 bytes, 180 needed"),
    ("trailing byte", forged(UP1, extend=b"\0"), "length_mismatch", "181 bytes"),
    ("flipped bit", forged(UP1, 60, UP1[60] ^ 1, reseal_crc=False), "checksum", "offset 176"),
    ("flipped crc", forged(DOWN1, 80, DOWN1[80] ^ 0x80, reseal_crc=False), "checksum", "offset 80"),
    ("zero epoch", forged(UP1, 8, 0, "<Q"), "zero_epoch", "epoch"),
    ("NaN position", forged(UP1, 48, float("nan"), "<d"), "non_finite", "up.position[0] (offset 48)"),
    ("inf e_tank", forged(UP1, 96, float("inf"), "<d"), "non_finite", "up.e_tank (offset 96)"),
    ("inf budget", forged(DOWN1, 40, float("-inf"), "<d"), "non_finite", "down.dh_budget (offset 40)"),
    ("negative credit", forged(DOWN1, 48, (-5).to_bytes(16, "little", signed=True), "<16s"), "negative_total",
     "down.credit_total_aj (offset 48)"),
    ("negative debited", forged(UP1, 136, (-1).to_bytes(16, "little", signed=True), "<16s"), "negative_total",
     "up.debited_aj (offset 136)"),
    ("negative unpaid", forged(UP1, 152, (-1).to_bytes(16, "little", signed=True), "<16s"), "negative_total",
     "up.unpaid_aj (offset 152)"),
]


@pytest.mark.parametrize("name,data,kind,text", CASES, ids=[c[0] for c in CASES])
def test_forged_messages_are_refused_with_the_rust_error_kind(name, data, kind, text):
    with pytest.raises(wire.WireError) as e:
        wire.decode(data)
    assert e.value.kind == kind, str(e.value)
    assert text in str(e.value), str(e.value)
    assert isinstance(e.value, ValueError)


def test_kind_port_and_dof_are_checked_when_asked():
    with pytest.raises(wire.WireError) as e:
        wire.decode_down(UP1)
    assert e.value.kind == "wrong_kind"
    with pytest.raises(wire.WireError) as e:
        wire.decode_up(UP1, port=wire.VELOCITY_MOMENTUM)
    assert e.value.kind == "port_mismatch" and "force_position" in str(e.value)
    with pytest.raises(wire.WireError) as e:
        wire.decode_up(UP1, dof=3)
    assert e.value.kind == "dof_mismatch" and "expected 3" in str(e.value)
    with pytest.raises(ValueError, match="port must be"):
        wire.decode_up(UP1, port="force")
    # the forgeries change nothing: the genuine bytes still decode to the same message
    assert wire.decode(UP1) == wire.decode(bytearray(UP1)) == wire.decode(memoryview(UP1))
