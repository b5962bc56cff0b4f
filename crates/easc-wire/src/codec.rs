//! The binary messages, version 3.
//!
//! All integers and floats are little-endian; floats are IEEE-754 binary64 bit patterns. Every
//! message is a 32-byte header, a body whose length is fixed by the kind and the number of
//! degrees of freedom `N`, and a CRC-32 (IEEE 802.3, reflected, as in zlib) of everything
//! before it.
//!
//! | offset | size | field | notes |
//! |---|---|---|---|
//! | 0 | 2 | magic | `"ES"` (0x45 0x53) |
//! | 2 | 1 | version | [`WIRE_VERSION`] = 3 |
//! | 3 | 1 | kind | 1 = [`Down`], 2 = [`Up`] |
//! | 4 | 1 | dof | `N`, 1..=[`MAX_DOF`] |
//! | 5 | 1 | flags | bit 7 [`FLAG_VELOCITY_MOMENTUM`] (both kinds), the rest per kind; undefined bits must be 0 |
//! | 6 | 2 | length | total bytes, trailer included |
//! | 8 | 8 | epoch | session id of the sender, never 0 |
//! | 16 | 8 | seq | sequence number within the epoch, from 0 |
//! | 24 | 8 | tick | loop tick the message belongs to |
//! | 32 | … | body | see [`Down`] and [`Up`] |
//! | len−4 | 4 | crc32 | of bytes `0..len−4` |
//!
//! **Down** body (`76 + 8N` bytes in all, 84 for one DOF): `setpoint: [f64; N]`,
//! `dh_budget: f64`, `credit_total_aj: i128`, `debit_total_aj: i128`. Flags: bit 0 `END` (the
//! plan is over), bit 1 `IN_WINDOW` (budget window open).
//!
//! **Up** body (`148 + 32N` bytes, 180 for one DOF): `down_epoch: u64`, `applied_seq: u64`,
//! `position: [f64; N]`, `law_position: [f64; N]`, `velocity: [f64; N]`,
//! `steering: [f64; N]`, `e_kin`, `e_pot`,
//! `e_tank`, `dh_ex`, `robot_e_kin: f64`, `credited_aj: i128`, `debited_aj: i128`,
//! `unpaid_aj: i128`, `rejected: u32`, `ignored: u32`. Flags: bit 0 `WATCHDOG` (tripped), bit 1 `IDLE` (no
//! session followed yet), bit 2 `APPLIED` (`applied_seq` is valid).
//!
//! **Causality.** Bit 7 of the flags of either kind says which power port the sender's
//! layers run ([`PortKind`]): clear for force/position (paper eq. 1: steering force, feedback
//! position), set for velocity/momentum (eq. 2: steering velocity, feedback momentum). The
//! setpoint is a position either way; `steering` is a force [N] or a velocity [m/s]. A host
//! decodes with [`Down::decode_on`] / [`Up::decode_on`], which refuse a message of the other
//! causality ([`WireError::PortMismatch`]) without changing anything, so a force/position
//! sequence node and a velocity/momentum loop node never misread each other.
//!
//! Version 1 (no causality bit, no `law_position`, no `robot_e_kin`) and version 2 (no
//! `unpaid_aj`) are refused as [`WireError::UnsupportedVersion`]: a peer of another build is
//! named, not misread.
//!
//! Decoding checks, in this order: length ≥ header, ≤ [`MAX_MESSAGE_LEN`]; magic; version;
//! kind; dof; flags; length field = byte count = length implied by kind and dof; CRC; epoch ≠ 0;
//! every float finite; totals ≥ 0. The output is written only when all checks pass.

use crate::crc::crc32;
use crate::error::WireError;

/// The version this crate encodes and decodes.
pub const WIRE_VERSION: u8 = 3;
/// Largest number of degrees of freedom a message can carry: the largest dimension a host
/// can run ([`easc_core::MAX_DIMENSION`], from the one list of supported dimensions).
pub const MAX_DOF: usize = easc_core::MAX_DIMENSION;
/// Header size (bytes).
pub const HEADER_LEN: usize = 32;
/// Kind byte of a [`Down`] message.
pub const KIND_DOWN: u8 = 1;
/// Kind byte of an [`Up`] message.
pub const KIND_UP: u8 = 2;
const MAGIC: [u8; 2] = *b"ES";
const CRC_LEN: usize = 4;

/// Length of a [`Down`] message for `n` degrees of freedom (bytes).
pub const fn down_len(n: usize) -> usize {
    HEADER_LEN + 8 * n + 8 + 32 + CRC_LEN
}
/// Length of an [`Up`] message for `n` degrees of freedom (bytes).
pub const fn up_len(n: usize) -> usize {
    HEADER_LEN + 16 + 32 * n + 40 + 48 + 8 + CRC_LEN
}
/// The largest valid message (bytes).
pub const MAX_MESSAGE_LEN: usize = up_len(MAX_DOF);

/// Down flag: the plan is over; the loop may stop following this epoch.
pub const DOWN_END: u8 = 0b01;
/// Down flag: the budget window is open.
pub const DOWN_IN_WINDOW: u8 = 0b10;
const DOWN_FLAGS: u8 = DOWN_END | DOWN_IN_WINDOW | FLAG_VELOCITY_MOMENTUM;
/// Up flag: the watchdog has tripped (holding position, no budget).
pub const UP_WATCHDOG: u8 = 0b001;
/// Up flag: no session followed yet.
pub const UP_IDLE: u8 = 0b010;
/// Up flag: `applied_seq` is valid.
pub const UP_APPLIED: u8 = 0b100;
const UP_FLAGS: u8 = UP_WATCHDOG | UP_IDLE | UP_APPLIED | FLAG_VELOCITY_MOMENTUM;
/// Flag of either kind: the sender runs a velocity/momentum port (clear: force/position).
pub const FLAG_VELOCITY_MOMENTUM: u8 = 0b1000_0000;

/// The power port (computation causality, paper section 4) a message's sender runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum PortKind {
    /// Steering force [N], feedback position [m] (eq. 1).
    #[default]
    ForcePosition,
    /// Steering velocity [m/s], feedback momentum [N·s] (eq. 2).
    VelocityMomentum,
}

impl PortKind {
    /// The port of the core's causality `C`.
    pub fn of<C: easc_core::ports::Causality<N>, const N: usize>() -> Self {
        match C::STEERING {
            easc_core::ports::Quantity::Velocity => PortKind::VelocityMomentum,
            _ => PortKind::ForcePosition,
        }
    }
    /// The name the model language gives it.
    pub const fn name(self) -> &'static str {
        match self {
            PortKind::ForcePosition => "force_position",
            PortKind::VelocityMomentum => "velocity_momentum",
        }
    }
    const fn flag(self) -> u8 {
        match self {
            PortKind::ForcePosition => 0,
            PortKind::VelocityMomentum => FLAG_VELOCITY_MOMENTUM,
        }
    }
    const fn from_flags(flags: u8) -> Self {
        if flags & FLAG_VELOCITY_MOMENTUM != 0 {
            PortKind::VelocityMomentum
        } else {
            PortKind::ForcePosition
        }
    }
}

impl std::fmt::Display for PortKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The common header of every message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// 1 = down, 2 = up.
    pub kind: u8,
    /// Degrees of freedom.
    pub dof: usize,
    /// Flag bits.
    pub flags: u8,
    /// Session id of the sender.
    pub epoch: u64,
    /// Sequence number within the epoch.
    pub seq: u64,
    /// Loop tick the message belongs to.
    pub tick: u64,
}

/// Sequence layer → loop layer: setpoint `sp(k)` and budget `ΔH_budget(k)` for loop tick `k`.
///
/// `credit_total_aj` / `debit_total_aj` are the sender's running sums, in this epoch and up to
/// and including this message, of the positive budget quanta and of the magnitudes of the
/// negative ones, in attojoules (rounded per quantum exactly as
/// [`easc_core::energy::EnergyTank`] rounds). The loop credits differences of these totals, so
/// every quantum counts at most once whatever the link does (see [`crate::ledger`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Down<const N: usize> {
    /// Session id of the sequence process (never 0).
    pub epoch: u64,
    /// Sequence number within the epoch, from 0.
    pub seq: u64,
    /// Loop tick this setpoint belongs to.
    pub tick: u64,
    /// The plan is over.
    pub end: bool,
    /// Budget window open.
    pub in_window: bool,
    /// The sender's power port.
    pub port: PortKind,
    /// Position setpoint (m).
    pub setpoint: [f64; N],
    /// Budget quantum of this tick (J).
    pub dh_budget: f64,
    /// Σ positive quanta sent in this epoch through this message (aJ).
    pub credit_total_aj: i128,
    /// Σ |negative quanta| sent in this epoch through this message (aJ).
    pub debit_total_aj: i128,
}

impl<const N: usize> Default for Down<N> {
    fn default() -> Self {
        Self {
            epoch: 1,
            seq: 0,
            tick: 0,
            end: false,
            in_window: false,
            port: PortKind::ForcePosition,
            setpoint: [0.0; N],
            dh_budget: 0.0,
            credit_total_aj: 0,
            debit_total_aj: 0,
        }
    }
}

/// Loop layer → sequence layer: feedback `Fb_rbt`, `Fb_LC`, energy state and the loop's ledger,
/// sampled at loop tick `tick`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Up<const N: usize> {
    /// Session id of the loop process (never 0).
    pub epoch: u64,
    /// Sequence number of this report within the loop's session.
    pub seq: u64,
    /// Loop tick of the sample.
    pub tick: u64,
    /// Watchdog tripped.
    pub watchdog: bool,
    /// No sequence session followed yet.
    pub idle: bool,
    /// The sequence epoch the loop follows (0: none).
    pub down_epoch: u64,
    /// Highest down sequence number accepted in `down_epoch`.
    pub applied_seq: Option<u64>,
    /// The sender's power port (what `steering` is).
    pub port: PortKind,
    /// Robot position (m), as the physical system has it.
    pub position: [f64; N],
    /// The robot position the control law believes in (m): `position` itself on a
    /// force/position port (the feedback), the law's own estimate on a velocity/momentum one.
    /// The sequence layer's feedback.
    pub law_position: [f64; N],
    /// Robot velocity (m/s).
    pub velocity: [f64; N],
    /// `Fb_LC`: the steering held over the next interval, force (N) or velocity (m/s).
    pub steering: [f64; N],
    /// `E_kin` (J).
    pub e_kin: f64,
    /// `E_pot` (J).
    pub e_pot: f64,
    /// `E_tank` (J).
    pub e_tank: f64,
    /// `ΔH_ex` of this tick (J).
    pub dh_ex: f64,
    /// Kinetic energy of the physical system itself (J), where the sender knows it (a
    /// simulated robot); 0 otherwise.
    pub robot_e_kin: f64,
    /// Positive budget credited from `down_epoch` (aJ).
    pub credited_aj: i128,
    /// Negative budget (magnitude) debited from `down_epoch` (aJ).
    pub debited_aj: i128,
    /// Σ energy the loop's passivity limiter withheld that its tank could not have paid,
    /// exactly (aJ, ≥ 0; 0 without a limiter): the loop layer's
    /// [`LoopCounters::unpaid_aj`](easc_core::layers::LoopCounters::unpaid_aj). The sequence
    /// side's detector watches `e_tank` less this ([`easc_core::layers::Up::e_balance`]).
    pub unpaid_aj: i128,
    /// Down messages rejected so far (decode, range, stale session).
    pub rejected: u32,
    /// Down messages ignored so far as already credited (duplicates, reordered).
    pub ignored: u32,
}

impl<const N: usize> Default for Up<N> {
    fn default() -> Self {
        Self {
            epoch: 1,
            seq: 0,
            tick: 0,
            watchdog: false,
            idle: true,
            down_epoch: 0,
            applied_seq: None,
            port: PortKind::ForcePosition,
            position: [0.0; N],
            law_position: [0.0; N],
            velocity: [0.0; N],
            steering: [0.0; N],
            e_kin: 0.0,
            e_pot: 0.0,
            e_tank: 0.0,
            dh_ex: 0.0,
            robot_e_kin: 0.0,
            credited_aj: 0,
            debited_aj: 0,
            unpaid_aj: 0,
            rejected: 0,
            ignored: 0,
        }
    }
}

struct Writer<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl Writer<'_> {
    #[inline]
    fn put(&mut self, b: &[u8]) {
        self.buf[self.at..self.at + b.len()].copy_from_slice(b);
        self.at += b.len();
    }
    #[inline]
    fn f64s(&mut self, v: &[f64]) {
        for x in v {
            self.put(&x.to_le_bytes());
        }
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    #[inline]
    fn take<const K: usize>(&mut self) -> [u8; K] {
        let mut a = [0u8; K];
        a.copy_from_slice(&self.buf[self.at..self.at + K]);
        self.at += K;
        a
    }
    #[inline]
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    #[inline]
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    #[inline]
    fn i128(&mut self) -> i128 {
        i128::from_le_bytes(self.take())
    }
    #[inline]
    fn f64(&mut self, field: &'static str, index: usize) -> Result<f64, WireError> {
        let v = f64::from_le_bytes(self.take());
        if v.is_finite() {
            Ok(v)
        } else {
            Err(WireError::NonFinite {
                field,
                index,
                value: v,
            })
        }
    }
    #[inline]
    fn f64s<const N: usize>(&mut self, field: &'static str) -> Result<[f64; N], WireError> {
        let mut a = [0.0; N];
        for (i, x) in a.iter_mut().enumerate() {
            *x = self.f64(field, i)?;
        }
        Ok(a)
    }
}

fn check_dof<const N: usize>() -> Result<(), WireError> {
    if N == 0 || N > MAX_DOF {
        return Err(WireError::DofMismatch {
            expected: MAX_DOF,
            got: N,
        });
    }
    Ok(())
}

fn write_header(w: &mut Writer<'_>, h: &Header, len: usize) {
    w.put(&MAGIC);
    w.put(&[WIRE_VERSION, h.kind, h.dof as u8, h.flags]);
    w.put(&(len as u16).to_le_bytes());
    w.put(&h.epoch.to_le_bytes());
    w.put(&h.seq.to_le_bytes());
    w.put(&h.tick.to_le_bytes());
}

fn finish(buf: &mut [u8], len: usize) -> usize {
    let c = crc32(&buf[..len - CRC_LEN]);
    buf[len - CRC_LEN..len].copy_from_slice(&c.to_le_bytes());
    len
}

/// Read and check the header of any message: size bounds, magic, version, kind, dof, flags, the
/// length field against the byte count and the kind's layout, and the CRC. Nothing else is
/// read.
pub fn peek_header(bytes: &[u8]) -> Result<Header, WireError> {
    if bytes.len() < HEADER_LEN + CRC_LEN {
        return Err(WireError::Truncated {
            what: "header",
            needed: HEADER_LEN + CRC_LEN,
            got: bytes.len(),
        });
    }
    if bytes.len() > MAX_MESSAGE_LEN {
        return Err(WireError::Oversized {
            max: MAX_MESSAGE_LEN,
            got: bytes.len(),
        });
    }
    if bytes[0..2] != MAGIC {
        return Err(WireError::BadMagic {
            got: [bytes[0], bytes[1]],
        });
    }
    if bytes[2] != WIRE_VERSION {
        return Err(WireError::UnsupportedVersion {
            expected: WIRE_VERSION,
            got: bytes[2],
        });
    }
    let kind = bytes[3];
    let dof = bytes[4] as usize;
    let flags = bytes[5];
    let (what, defined, expected) = match kind {
        KIND_DOWN => ("down", DOWN_FLAGS, down_len(dof)),
        KIND_UP => ("up", UP_FLAGS, up_len(dof)),
        other => {
            return Err(WireError::WrongKind {
                expected: 0,
                got: other,
            })
        }
    };
    if dof == 0 || dof > MAX_DOF {
        return Err(WireError::DofMismatch {
            expected: MAX_DOF,
            got: dof,
        });
    }
    if flags & !defined != 0 {
        return Err(WireError::UnknownFlags { flags, defined });
    }
    let declared = u16::from_le_bytes([bytes[6], bytes[7]]) as usize;
    if declared != expected {
        return Err(WireError::LengthMismatch {
            what,
            expected,
            got: declared,
        });
    }
    if bytes.len() < expected {
        return Err(WireError::Truncated {
            what,
            needed: expected,
            got: bytes.len(),
        });
    }
    if bytes.len() > expected {
        return Err(WireError::LengthMismatch {
            what,
            expected,
            got: bytes.len(),
        });
    }
    let computed = crc32(&bytes[..expected - CRC_LEN]);
    let got = u32::from_le_bytes([
        bytes[expected - 4],
        bytes[expected - 3],
        bytes[expected - 2],
        bytes[expected - 1],
    ]);
    if computed != got {
        return Err(WireError::Checksum { computed, got });
    }
    let mut r = Reader { buf: bytes, at: 8 };
    Ok(Header {
        kind,
        dof,
        flags,
        epoch: r.u64(),
        seq: r.u64(),
        tick: r.u64(),
    })
}

fn header_for<const N: usize>(bytes: &[u8], kind: u8) -> Result<Header, WireError> {
    check_dof::<N>()?;
    let h = peek_header(bytes)?;
    if h.kind != kind {
        return Err(WireError::WrongKind {
            expected: kind,
            got: h.kind,
        });
    }
    if h.dof != N {
        return Err(WireError::DofMismatch {
            expected: N,
            got: h.dof,
        });
    }
    Ok(h)
}

impl<const N: usize> Down<N> {
    /// Encoded length (bytes).
    pub const LEN: usize = down_len(N);

    /// Encode into `buf`; returns the number of bytes written. Non-finite values are refused
    /// (the receiver would reject them anyway).
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, WireError> {
        check_dof::<N>()?;
        let len = Self::LEN;
        if buf.len() < len {
            return Err(WireError::BufferTooSmall {
                needed: len,
                have: buf.len(),
            });
        }
        if self.epoch == 0 {
            return Err(WireError::ZeroEpoch { what: "down" });
        }
        for (i, x) in self.setpoint.iter().enumerate() {
            if !x.is_finite() {
                return Err(WireError::NonFinite {
                    field: "setpoint",
                    index: i,
                    value: *x,
                });
            }
        }
        if !self.dh_budget.is_finite() {
            return Err(WireError::NonFinite {
                field: "dh_budget",
                index: 0,
                value: self.dh_budget,
            });
        }
        for (field, v) in [
            ("credit_total_aj", self.credit_total_aj),
            ("debit_total_aj", self.debit_total_aj),
        ] {
            if v < 0 {
                return Err(WireError::NegativeTotal { field, value: v });
            }
        }
        let flags = if self.end { DOWN_END } else { 0 }
            | if self.in_window { DOWN_IN_WINDOW } else { 0 }
            | self.port.flag();
        let mut w = Writer { buf, at: 0 };
        write_header(
            &mut w,
            &Header {
                kind: KIND_DOWN,
                dof: N,
                flags,
                epoch: self.epoch,
                seq: self.seq,
                tick: self.tick,
            },
            len,
        );
        w.f64s(&self.setpoint);
        w.put(&self.dh_budget.to_le_bytes());
        w.put(&self.credit_total_aj.to_le_bytes());
        w.put(&self.debit_total_aj.to_le_bytes());
        Ok(finish(w.buf, len))
    }

    /// Decode and check; on error `self` is unchanged.
    pub fn decode_into(&mut self, bytes: &[u8]) -> Result<(), WireError> {
        let h = header_for::<N>(bytes, KIND_DOWN)?;
        if h.epoch == 0 {
            return Err(WireError::ZeroEpoch { what: "down" });
        }
        let mut r = Reader {
            buf: bytes,
            at: HEADER_LEN,
        };
        let setpoint = r.f64s::<N>("setpoint")?;
        let dh_budget = r.f64("dh_budget", 0)?;
        let credit_total_aj = r.i128();
        let debit_total_aj = r.i128();
        for (field, v) in [
            ("credit_total_aj", credit_total_aj),
            ("debit_total_aj", debit_total_aj),
        ] {
            if v < 0 {
                return Err(WireError::NegativeTotal { field, value: v });
            }
        }
        *self = Down {
            epoch: h.epoch,
            seq: h.seq,
            tick: h.tick,
            end: h.flags & DOWN_END != 0,
            in_window: h.flags & DOWN_IN_WINDOW != 0,
            port: PortKind::from_flags(h.flags),
            setpoint,
            dh_budget,
            credit_total_aj,
            debit_total_aj,
        };
        Ok(())
    }

    /// Decode and check as [`decode_into`](Self::decode_into), and refuse a message whose
    /// sender runs another power port than `port` ([`WireError::PortMismatch`]); on error
    /// `self` is unchanged.
    pub fn decode_on(&mut self, bytes: &[u8], port: PortKind) -> Result<(), WireError> {
        let got = PortKind::from_flags(header_for::<N>(bytes, KIND_DOWN)?.flags);
        if got != port {
            return Err(WireError::PortMismatch {
                what: "down",
                expected: port,
                got,
            });
        }
        self.decode_into(bytes)
    }

    /// Decode into a new value.
    pub fn decode(bytes: &[u8]) -> Result<Self, WireError> {
        let mut d = Self::default();
        d.decode_into(bytes)?;
        Ok(d)
    }
}

impl<const N: usize> Up<N> {
    /// Encoded length (bytes).
    pub const LEN: usize = up_len(N);

    /// Encode into `buf`; returns the number of bytes written.
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, WireError> {
        check_dof::<N>()?;
        let len = Self::LEN;
        if buf.len() < len {
            return Err(WireError::BufferTooSmall {
                needed: len,
                have: buf.len(),
            });
        }
        if self.epoch == 0 {
            return Err(WireError::ZeroEpoch { what: "up" });
        }
        let scalars = [
            ("e_kin", self.e_kin),
            ("e_pot", self.e_pot),
            ("e_tank", self.e_tank),
            ("dh_ex", self.dh_ex),
            ("robot_e_kin", self.robot_e_kin),
        ];
        for (field, v) in [
            ("position", &self.position),
            ("law_position", &self.law_position),
            ("velocity", &self.velocity),
            ("steering", &self.steering),
        ] {
            for (i, x) in v.iter().enumerate() {
                if !x.is_finite() {
                    return Err(WireError::NonFinite {
                        field,
                        index: i,
                        value: *x,
                    });
                }
            }
        }
        for (field, v) in scalars {
            if !v.is_finite() {
                return Err(WireError::NonFinite {
                    field,
                    index: 0,
                    value: v,
                });
            }
        }
        for (field, v) in [
            ("credited_aj", self.credited_aj),
            ("debited_aj", self.debited_aj),
            ("unpaid_aj", self.unpaid_aj),
        ] {
            if v < 0 {
                return Err(WireError::NegativeTotal { field, value: v });
            }
        }
        let flags = if self.watchdog { UP_WATCHDOG } else { 0 }
            | if self.idle { UP_IDLE } else { 0 }
            | if self.applied_seq.is_some() {
                UP_APPLIED
            } else {
                0
            }
            | self.port.flag();
        let mut w = Writer { buf, at: 0 };
        write_header(
            &mut w,
            &Header {
                kind: KIND_UP,
                dof: N,
                flags,
                epoch: self.epoch,
                seq: self.seq,
                tick: self.tick,
            },
            len,
        );
        w.put(&self.down_epoch.to_le_bytes());
        w.put(&self.applied_seq.unwrap_or(0).to_le_bytes());
        w.f64s(&self.position);
        w.f64s(&self.law_position);
        w.f64s(&self.velocity);
        w.f64s(&self.steering);
        w.f64s(&[
            self.e_kin,
            self.e_pot,
            self.e_tank,
            self.dh_ex,
            self.robot_e_kin,
        ]);
        w.put(&self.credited_aj.to_le_bytes());
        w.put(&self.debited_aj.to_le_bytes());
        w.put(&self.unpaid_aj.to_le_bytes());
        w.put(&self.rejected.to_le_bytes());
        w.put(&self.ignored.to_le_bytes());
        Ok(finish(w.buf, len))
    }

    /// Decode and check; on error `self` is unchanged.
    pub fn decode_into(&mut self, bytes: &[u8]) -> Result<(), WireError> {
        let h = header_for::<N>(bytes, KIND_UP)?;
        if h.epoch == 0 {
            return Err(WireError::ZeroEpoch { what: "up" });
        }
        let mut r = Reader {
            buf: bytes,
            at: HEADER_LEN,
        };
        let down_epoch = r.u64();
        let applied = r.u64();
        let position = r.f64s::<N>("position")?;
        let law_position = r.f64s::<N>("law_position")?;
        let velocity = r.f64s::<N>("velocity")?;
        let steering = r.f64s::<N>("steering")?;
        let e_kin = r.f64("e_kin", 0)?;
        let e_pot = r.f64("e_pot", 0)?;
        let e_tank = r.f64("e_tank", 0)?;
        let dh_ex = r.f64("dh_ex", 0)?;
        let robot_e_kin = r.f64("robot_e_kin", 0)?;
        let credited_aj = r.i128();
        let debited_aj = r.i128();
        let unpaid_aj = r.i128();
        for (field, v) in [
            ("credited_aj", credited_aj),
            ("debited_aj", debited_aj),
            ("unpaid_aj", unpaid_aj),
        ] {
            if v < 0 {
                return Err(WireError::NegativeTotal { field, value: v });
            }
        }
        let rejected = r.u32();
        let ignored = r.u32();
        *self = Up {
            epoch: h.epoch,
            seq: h.seq,
            tick: h.tick,
            watchdog: h.flags & UP_WATCHDOG != 0,
            idle: h.flags & UP_IDLE != 0,
            down_epoch,
            applied_seq: (h.flags & UP_APPLIED != 0).then_some(applied),
            port: PortKind::from_flags(h.flags),
            position,
            law_position,
            velocity,
            steering,
            e_kin,
            e_pot,
            e_tank,
            dh_ex,
            robot_e_kin,
            credited_aj,
            debited_aj,
            unpaid_aj,
            rejected,
            ignored,
        };
        Ok(())
    }

    /// Decode and check as [`decode_into`](Self::decode_into), and refuse a message whose
    /// sender runs another power port than `port` ([`WireError::PortMismatch`]); on error
    /// `self` is unchanged.
    pub fn decode_on(&mut self, bytes: &[u8], port: PortKind) -> Result<(), WireError> {
        let got = PortKind::from_flags(header_for::<N>(bytes, KIND_UP)?.flags);
        if got != port {
            return Err(WireError::PortMismatch {
                what: "up",
                expected: port,
                got,
            });
        }
        self.decode_into(bytes)
    }

    /// Decode into a new value.
    pub fn decode(bytes: &[u8]) -> Result<Self, WireError> {
        let mut u = Self::default();
        u.decode_into(bytes)?;
        Ok(u)
    }
}
