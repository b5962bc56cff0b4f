"""Decoder of easc's wire messages (``easc-wire``, version 3), in pure Python.

The two messages between the sequence node and the loop node of a distributed run
(``docs/distributed.md``, "The messages"): :class:`Down` (sequence -> loop: setpoint and
energy budget) and :class:`Up` (loop -> sequence: feedback, energy state, ledger). The fields
have the Rust names (``crates/easc-wire/src/codec.rs``); vectors are tuples of ``N`` floats,
attojoule totals Python ints.

The decoder checks what the Rust one checks, in the same order, and raises
:class:`WireError` (a ``ValueError``) with the Rust error's ``kind`` (``truncated``,
``oversized``, ``length_mismatch``, ``bad_magic``, ``unsupported_version``, ``wrong_kind``,
``dof_mismatch``, ``unknown_flags``, ``port_mismatch``, ``checksum``, ``zero_epoch``,
``non_finite``, ``negative_total``) and a message naming the field and byte offset.

>>> import easc.wire as wire
>>> wire.up_len(1), wire.down_len(1)
(180, 84)

Needs nothing but the standard library (``struct``, ``zlib``), so a monitor can use it
without the compiled extension.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from typing import Optional, Tuple, Union

__all__ = [
    "WIRE_VERSION",
    "MAX_DOF",
    "HEADER_LEN",
    "KIND_DOWN",
    "KIND_UP",
    "FORCE_POSITION",
    "VELOCITY_MOMENTUM",
    "WireError",
    "Header",
    "Down",
    "Up",
    "down_len",
    "up_len",
    "peek_header",
    "decode",
    "decode_down",
    "decode_up",
]

WIRE_VERSION = 3
MAX_DOF = 12
HEADER_LEN = 32
KIND_DOWN = 1
KIND_UP = 2
MAGIC = b"ES"
CRC_LEN = 4
MAX_MESSAGE_LEN = HEADER_LEN + 16 + 32 * MAX_DOF + 40 + 48 + 8 + CRC_LEN

DOWN_END = 0b01
DOWN_IN_WINDOW = 0b10
UP_WATCHDOG = 0b001
UP_IDLE = 0b010
UP_APPLIED = 0b100
FLAG_VELOCITY_MOMENTUM = 0b1000_0000
DOWN_FLAGS = DOWN_END | DOWN_IN_WINDOW | FLAG_VELOCITY_MOMENTUM
UP_FLAGS = UP_WATCHDOG | UP_IDLE | UP_APPLIED | FLAG_VELOCITY_MOMENTUM

#: The power port names (``PortKind::name`` in Rust): flag 128 clear / set.
FORCE_POSITION = "force_position"
VELOCITY_MOMENTUM = "velocity_momentum"

_HEADER = struct.Struct("<2sBBBBHQQQ")


def down_len(n: int) -> int:
    """Length in bytes of a :class:`Down` message of ``n`` DOF."""
    return HEADER_LEN + 8 * n + 8 + 32 + CRC_LEN


def up_len(n: int) -> int:
    """Length in bytes of an :class:`Up` message of ``n`` DOF."""
    return HEADER_LEN + 16 + 32 * n + 40 + 48 + 8 + CRC_LEN


class WireError(ValueError):
    """A message that does not decode; ``kind`` is the Rust ``WireError::kind()``."""

    def __init__(self, kind: str, message: str):
        super().__init__(f"{kind}: {message}")
        self.kind = kind


@dataclass(frozen=True)
class Header:
    """The common header (32 bytes) of every message."""

    kind: int
    dof: int
    flags: int
    epoch: int
    seq: int
    tick: int


@dataclass(frozen=True)
class Down:
    """Sequence layer -> loop layer: setpoint ``sp(k)`` and budget ``dH_budget(k)`` for loop
    tick ``tick`` (``easc_wire::Down``)."""

    epoch: int
    seq: int
    tick: int
    end: bool
    in_window: bool
    port: str
    setpoint: Tuple[float, ...]
    dh_budget: float
    credit_total_aj: int
    debit_total_aj: int


@dataclass(frozen=True)
class Up:
    """Loop layer -> sequence layer: feedback, energy state and the loop's ledger at loop tick
    ``tick`` (``easc_wire::Up``)."""

    epoch: int
    seq: int
    tick: int
    watchdog: bool
    idle: bool
    down_epoch: int
    applied_seq: Optional[int]
    port: str
    position: Tuple[float, ...]
    law_position: Tuple[float, ...]
    velocity: Tuple[float, ...]
    steering: Tuple[float, ...]
    e_kin: float
    e_pot: float
    e_tank: float
    dh_ex: float
    robot_e_kin: float
    credited_aj: int
    debited_aj: int
    #: Energy the loop's passivity limiter withheld that its tank could not have paid [aJ]
    #: (>= 0, 0 without a limiter); the sequence side's detector watches ``e_tank`` less it.
    unpaid_aj: int
    rejected: int
    ignored: int


def _port(flags: int) -> str:
    return VELOCITY_MOMENTUM if flags & FLAG_VELOCITY_MOMENTUM else FORCE_POSITION


def peek_header(data: bytes) -> Header:
    """Read and check the header of any message: size bounds, magic, version, kind, DOF,
    flags, the length field against the byte count and the kind's layout, and the CRC-32."""
    b = bytes(data)
    n = len(b)
    if n < HEADER_LEN + CRC_LEN:
        raise WireError("truncated", f"header: {n} bytes, at least {HEADER_LEN + CRC_LEN} needed")
    if n > MAX_MESSAGE_LEN:
        raise WireError("oversized", f"{n} bytes, at most {MAX_MESSAGE_LEN}")
    magic, version, kind, dof, flags, declared, epoch, seq, tick = _HEADER.unpack_from(b, 0)
    if magic != MAGIC:
        raise WireError("bad_magic", f"bytes 0..2 are {magic!r}, expected {MAGIC!r}")
    if version != WIRE_VERSION:
        raise WireError("unsupported_version", f"byte 2: version {version}, expected {WIRE_VERSION}")
    if kind == KIND_DOWN:
        what, defined, expected = "down", DOWN_FLAGS, down_len(dof)
    elif kind == KIND_UP:
        what, defined, expected = "up", UP_FLAGS, up_len(dof)
    else:
        raise WireError("wrong_kind", f"byte 3: kind {kind}, expected {KIND_DOWN} (down) or {KIND_UP} (up)")
    if not 1 <= dof <= MAX_DOF:
        raise WireError("dof_mismatch", f"byte 4: {dof} DOF, expected 1..={MAX_DOF}")
    if flags & ~defined & 0xFF:
        raise WireError("unknown_flags", f"byte 5: flags {flags:#010b}, defined for {what}: {defined:#010b}")
    if declared != expected:
        raise WireError("length_mismatch", f"{what}: length field (bytes 6..8) {declared}, expected {expected}")
    if n < expected:
        raise WireError("truncated", f"{what}: {n} bytes, {expected} needed")
    if n > expected:
        raise WireError("length_mismatch", f"{what}: {n} bytes, expected {expected}")
    computed = zlib.crc32(b[: expected - CRC_LEN])
    (got,) = struct.unpack_from("<I", b, expected - CRC_LEN)
    if computed != got:
        raise WireError(
            "checksum",
            f"{what}: CRC-32 at offset {expected - CRC_LEN} is {got:#010x}, computed {computed:#010x}",
        )
    return Header(kind, dof, flags, epoch, seq, tick)


class _Reader:
    def __init__(self, b: bytes, what: str):
        self.b, self.at, self.what = b, HEADER_LEN, what

    def u32(self) -> int:
        (v,) = struct.unpack_from("<I", self.b, self.at)
        self.at += 4
        return int(v)

    def u64(self) -> int:
        (v,) = struct.unpack_from("<Q", self.b, self.at)
        self.at += 8
        return int(v)

    def i128(self, field: str) -> int:
        v = int.from_bytes(self.b[self.at : self.at + 16], "little", signed=True)
        if v < 0:
            raise WireError("negative_total", f"{self.what}.{field} (offset {self.at}) is {v} aJ, must be >= 0")
        self.at += 16
        return v

    def f64s(self, field: str, n: int) -> Tuple[float, ...]:
        out = []
        for i in range(n):
            (v,) = struct.unpack_from("<d", self.b, self.at)
            if not math.isfinite(v):
                raise WireError("non_finite", f"{self.what}.{field}[{i}] (offset {self.at}) is {v}")
            out.append(v)
            self.at += 8
        return tuple(out)

    def f64(self, field: str) -> float:
        (v,) = struct.unpack_from("<d", self.b, self.at)
        if not math.isfinite(v):
            raise WireError("non_finite", f"{self.what}.{field} (offset {self.at}) is {v}")
        self.at += 8
        return float(v)


def _checked(data: bytes, kind: int, dof: Optional[int], port: Optional[str]) -> Header:
    h = peek_header(data)
    what = "down" if kind == KIND_DOWN else "up"
    if h.kind != kind:
        raise WireError("wrong_kind", f"byte 3: kind {h.kind}, expected {kind} ({what})")
    if dof is not None and h.dof != dof:
        raise WireError("dof_mismatch", f"byte 4: {h.dof} DOF, expected {dof}")
    if port is not None:
        if port not in (FORCE_POSITION, VELOCITY_MOMENTUM):
            raise ValueError(f"port must be {FORCE_POSITION!r} or {VELOCITY_MOMENTUM!r}, got {port!r}")
        if _port(h.flags) != port:
            raise WireError("port_mismatch", f"{what}: the sender runs {_port(h.flags)}, expected {port}")
    if h.epoch == 0:
        raise WireError("zero_epoch", f"{what}: epoch (bytes 8..16) is 0")
    return h


def decode_down(data: bytes, dof: Optional[int] = None, port: Optional[str] = None) -> Down:
    """Decode and check a :class:`Down` message (of ``dof`` DOF and power ``port`` when given)."""
    b = bytes(data)
    h = _checked(b, KIND_DOWN, dof, port)
    r = _Reader(b, "down")
    setpoint = r.f64s("setpoint", h.dof)
    dh_budget = r.f64("dh_budget")
    credit = r.i128("credit_total_aj")
    debit = r.i128("debit_total_aj")
    return Down(
        epoch=h.epoch,
        seq=h.seq,
        tick=h.tick,
        end=bool(h.flags & DOWN_END),
        in_window=bool(h.flags & DOWN_IN_WINDOW),
        port=_port(h.flags),
        setpoint=setpoint,
        dh_budget=dh_budget,
        credit_total_aj=credit,
        debit_total_aj=debit,
    )


def decode_up(data: bytes, dof: Optional[int] = None, port: Optional[str] = None) -> Up:
    """Decode and check an :class:`Up` message (of ``dof`` DOF and power ``port`` when given)."""
    b = bytes(data)
    h = _checked(b, KIND_UP, dof, port)
    r = _Reader(b, "up")
    down_epoch = r.u64()
    applied = r.u64()
    n = h.dof
    position = r.f64s("position", n)
    law_position = r.f64s("law_position", n)
    velocity = r.f64s("velocity", n)
    steering = r.f64s("steering", n)
    e_kin, e_pot, e_tank = r.f64("e_kin"), r.f64("e_pot"), r.f64("e_tank")
    dh_ex, robot_e_kin = r.f64("dh_ex"), r.f64("robot_e_kin")
    credited = r.i128("credited_aj")
    debited = r.i128("debited_aj")
    unpaid = r.i128("unpaid_aj")
    rejected, ignored = r.u32(), r.u32()
    return Up(
        epoch=h.epoch,
        seq=h.seq,
        tick=h.tick,
        watchdog=bool(h.flags & UP_WATCHDOG),
        idle=bool(h.flags & UP_IDLE),
        down_epoch=down_epoch,
        applied_seq=applied if h.flags & UP_APPLIED else None,
        port=_port(h.flags),
        position=position,
        law_position=law_position,
        velocity=velocity,
        steering=steering,
        e_kin=e_kin,
        e_pot=e_pot,
        e_tank=e_tank,
        dh_ex=dh_ex,
        robot_e_kin=robot_e_kin,
        credited_aj=credited,
        debited_aj=debited,
        unpaid_aj=unpaid,
        rejected=rejected,
        ignored=ignored,
    )


def decode(data: bytes, dof: Optional[int] = None, port: Optional[str] = None) -> Union[Down, Up]:
    """Decode either message, by its kind byte."""
    h = peek_header(data)
    if h.kind == KIND_DOWN:
        return decode_down(data, dof, port)
    return decode_up(data, dof, port)
