//! The ROS 2 messages of easc's recordings, as ONE table ([`MsgDef`]) that drives both the
//! `ros2msg` schema text written into the file ([`MsgDef::schema_text`]) and the CDR encoder and
//! decoder ([`MsgWriter`], [`MsgReader`]): every write and read names the field's type, which is
//! checked against the next field of the table, so the bytes cannot drift from the schema.
//!
//! CDR here is little-endian plain CDR (XCDR1, the ROS 2 `cdr` encoding): a 4-byte
//! encapsulation header, then the fields in order, each primitive aligned to its size counted
//! from the end of the header; strings and sequences are a `uint32` count (strings: bytes
//! including the terminating NUL) followed by the elements.

/// Encapsulation header: plain CDR, little endian.
pub const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A field type of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ty {
    /// `bool` (one byte, 0 or 1).
    Bool,
    /// `int32`.
    I32,
    /// `uint32`.
    U32,
    /// `int64`.
    I64,
    /// `uint64`.
    U64,
    /// `float64`.
    F64,
    /// `string`.
    Str,
    /// `float64[]` (unbounded sequence: the DOF is the length).
    F64Seq,
    /// `string[]`.
    StrSeq,
    /// `builtin_interfaces/Time`.
    Time,
    /// `std_msgs/Header`.
    Header,
}

impl Ty {
    /// The type as written in a `.msg` file.
    pub const fn msg_name(self) -> &'static str {
        match self {
            Ty::Bool => "bool",
            Ty::I32 => "int32",
            Ty::U32 => "uint32",
            Ty::I64 => "int64",
            Ty::U64 => "uint64",
            Ty::F64 => "float64",
            Ty::Str => "string",
            Ty::F64Seq => "float64[]",
            Ty::StrSeq => "string[]",
            Ty::Time => "builtin_interfaces/Time",
            Ty::Header => "std_msgs/Header",
        }
    }
}

/// One field of a message definition.
#[derive(Debug, Clone, Copy)]
pub struct Field {
    /// Type.
    pub ty: Ty,
    /// Name.
    pub name: &'static str,
    /// Comment written after the field in the schema text (may be empty).
    pub doc: &'static str,
}

const fn f(ty: Ty, name: &'static str, doc: &'static str) -> Field {
    Field { ty, name, doc }
}

/// One message type: its full ROS 2 name and its fields in wire order. New fields are appended
/// at the end (readers of older files see fewer fields).
#[derive(Debug)]
pub struct MsgDef {
    /// `package/msg/Type`.
    pub name: &'static str,
    /// Comment at the top of the schema text.
    pub doc: &'static str,
    /// Fields in wire order.
    pub fields: &'static [Field],
}

/// `builtin_interfaces/msg/Time`.
pub static TIME: MsgDef = MsgDef {
    name: "builtin_interfaces/msg/Time",
    doc: "",
    fields: &[f(Ty::I32, "sec", ""), f(Ty::U32, "nanosec", "")],
};

/// `std_msgs/msg/Header`.
pub static STD_HEADER: MsgDef = MsgDef {
    name: "std_msgs/msg/Header",
    doc: "",
    fields: &[f(Ty::Time, "stamp", ""), f(Ty::Str, "frame_id", "")],
};

/// `sensor_msgs/msg/JointState`: per loop tick, stamp = when the feedback was sampled.
pub static JOINT_STATE: MsgDef = MsgDef {
    name: "sensor_msgs/msg/JointState",
    doc: "",
    fields: &[
        f(Ty::Header, "header", ""),
        f(Ty::StrSeq, "name", ""),
        f(Ty::F64Seq, "position", ""),
        f(Ty::F64Seq, "velocity", ""),
        f(Ty::F64Seq, "effort", ""),
    ],
};

/// `easc_msgs/msg/Setpoint`.
pub static SETPOINT: MsgDef = MsgDef {
    name: "easc_msgs/msg/Setpoint",
    doc: "Setpoint used by the loop controller at one loop tick (vectors have dof entries)",
    fields: &[
        f(
            Ty::Header,
            "header",
            "stamp = when the feedback of the tick was sampled",
        ),
        f(Ty::U64, "tick", "loop tick index k"),
        f(Ty::F64, "t", "nominal time k*T [s]"),
        f(Ty::U32, "dof", "degrees of freedom"),
        f(Ty::F64Seq, "position", "setpoint [m]"),
        f(Ty::F64Seq, "velocity", "setpoint velocity [m/s]"),
        f(
            Ty::F64Seq,
            "x_model",
            "estimator's robot-model position [m]",
        ),
        f(
            Ty::F64,
            "rate",
            "time-scaling rate of the adaptation (1 = nominal)",
        ),
        f(Ty::F64, "tau", "nominal plan time [s]"),
        f(Ty::Bool, "in_window", "budget window open"),
        f(
            Ty::Bool,
            "fresh",
            "a setpoint for exactly this tick arrived",
        ),
    ],
};

/// `easc_msgs/msg/EnergyState`.
pub static ENERGY: MsgDef = MsgDef {
    name: "easc_msgs/msg/EnergyState",
    doc: "The energy ledger of the loop controller at one loop tick [J]",
    fields: &[
        f(
            Ty::Header,
            "header",
            "stamp = when the feedback of the tick was sampled",
        ),
        f(Ty::U64, "tick", "loop tick index k"),
        f(Ty::F64, "t", "nominal time k*T [s]"),
        f(Ty::U32, "dof", "degrees of freedom"),
        f(Ty::F64, "dh_budget", "energy budget credited this tick [J]"),
        f(
            Ty::I64,
            "dh_budget_aj_high",
            "the exact count credited [aJ] = high*2^64 + low",
        ),
        f(Ty::U64, "dh_budget_aj_low", ""),
        f(
            Ty::F64,
            "dh_ex",
            "energy exchanged with the robot this tick [J]",
        ),
        f(Ty::F64, "e_tank", "tank level after the tick [J]"),
        f(
            Ty::F64,
            "e_kin",
            "kinetic energy reported by the loop controller [J]",
        ),
        f(Ty::F64, "e_pot", "potential energy of the control law [J]"),
        f(
            Ty::Bool,
            "limit_active",
            "the passivity limiter scaled the steering down",
        ),
        f(
            Ty::F64,
            "energy_withheld",
            "energy the passivity limiter withheld [J]",
        ),
        f(
            Ty::F64,
            "battery",
            "charge of the battery account after the tick [J]",
        ),
    ],
};

/// `easc_msgs/msg/Timing`.
pub static TIMING: MsgDef = MsgDef {
    name: "easc_msgs/msg/Timing",
    doc: "Timing of one tick of a layer",
    fields: &[
        f(
            Ty::Header,
            "header",
            "stamp = feedback sample (loop) / release (sequence)",
        ),
        f(Ty::U64, "tick", "tick index of the layer"),
        f(Ty::F64, "t", "nominal time [s] (sequence: release time)"),
        f(
            Ty::Time,
            "steering_stamp",
            "when the steering took effect (sequence: release)",
        ),
        f(Ty::I64, "wake_latency_ns", ""),
        f(Ty::I64, "compute_ns", ""),
        f(
            Ty::U64,
            "skipped_before",
            "releases skipped right before this tick",
        ),
        f(Ty::Bool, "deadline_missed", ""),
        f(Ty::Bool, "safe_mode", "the safe behaviour is active"),
    ],
};

/// `easc_msgs/msg/Event`.
pub static EVENT: MsgDef = MsgDef {
    name: "easc_msgs/msg/Event",
    doc: "One event of a layer",
    fields: &[
        f(Ty::Header, "header", "stamp = when it happened"),
        f(Ty::U64, "tick", "tick of the layer it happened in"),
        f(Ty::F64, "t", "time since the run start [s]"),
        f(Ty::Str, "layer", "loop or sequence"),
        f(Ty::Str, "kind", "see docs/recording.md"),
        f(Ty::F64, "value", "meaning depends on the kind"),
    ],
};

/// `easc_msgs/msg/RunInfo`.
pub static RUN_INFO: MsgDef = MsgDef {
    name: "easc_msgs/msg/RunInfo",
    doc: "The run description (first message of a recording)",
    fields: &[
        f(Ty::Header, "header", "stamp = the run start"),
        f(Ty::Str, "format", "easc-recording"),
        f(Ty::U32, "version", "recording format version"),
        f(Ty::Str, "scenario", ""),
        f(Ty::U32, "dof", "degrees of freedom"),
        f(Ty::Str, "mode", "realtime or simulation"),
        f(Ty::F64, "loop_period", "[s]"),
        f(Ty::U32, "sequence_divider", "sequence period in loop ticks"),
        f(Ty::F64, "tank_initial", "[J]"),
        f(
            Ty::F64Seq,
            "initial_feedback",
            "feedback before the first tick [m]",
        ),
        f(Ty::Str, "hardware", ""),
        f(Ty::U64, "start_unix_ns", "UNIX time of the run start [ns]"),
        f(
            Ty::Str,
            "json",
            "the whole run description as JSON (settings included)",
        ),
    ],
};

/// `easc_msgs/msg/Stats`.
pub static STATS: MsgDef = MsgDef {
    name: "easc_msgs/msg/Stats",
    doc: "End-of-run statistics (last message of a finished recording)",
    fields: &[
        f(Ty::Header, "header", "stamp = the end of the run"),
        f(
            Ty::U64,
            "records_dropped",
            "records the real-time queues could not take",
        ),
        f(Ty::F64, "budget_sent", "[J]"),
        f(Ty::F64, "budget_credited", "[J]"),
        f(Ty::F64, "budget_discarded", "[J]"),
        f(Ty::U64, "starved_ticks", ""),
        f(
            Ty::Str,
            "json",
            "the whole statistics as JSON (per-layer timing)",
        ),
    ],
};

/// Every message type easc writes (schemas of the file).
pub static MESSAGES: [&MsgDef; 7] = [
    &SETPOINT,
    &JOINT_STATE,
    &ENERGY,
    &TIMING,
    &EVENT,
    &RUN_INFO,
    &STATS,
];

impl MsgDef {
    /// The `.msg` text of this type alone.
    pub fn msg_text(&self) -> String {
        let mut s = String::new();
        if !self.doc.is_empty() {
            s += &format!("# {}\n", self.doc);
        }
        for x in self.fields {
            s += &format!("{} {}", x.ty.msg_name(), x.name);
            if !x.doc.is_empty() {
                s += &format!("  # {}", x.doc);
            }
            s.push('\n');
        }
        s
    }

    /// The `ros2msg` schema text as rosbag2 writes it: this type, then each type it uses
    /// after a line of 80 `=` and `MSG: package/Type`.
    pub fn schema_text(&self) -> String {
        let mut s = self.msg_text();
        let uses = |t: Ty| self.fields.iter().any(|x| x.ty == t);
        let mut deps: Vec<&MsgDef> = Vec::new();
        if uses(Ty::Header) {
            deps.push(&STD_HEADER);
        }
        if uses(Ty::Header) || uses(Ty::Time) {
            deps.push(&TIME);
        }
        for d in deps {
            s += &"=".repeat(80);
            s += &format!("\nMSG: {}\n", d.name.replacen("/msg/", "/", 1));
            s += &d.msg_text();
        }
        s
    }
}

/// Seconds and nanoseconds of a UNIX time in ns (`builtin_interfaces/Time`; seconds saturate
/// at `i32::MAX`, the year 2038).
pub fn time_parts(ns: u64) -> (i32, u32) {
    let sec = (ns / 1_000_000_000).min(i32::MAX as u64) as i32;
    (sec, (ns % 1_000_000_000) as u32)
}

/// Encodes one message of a [`MsgDef`] into a reused buffer (no allocation once it has grown);
/// each call must be the next field of the table, else [`MsgWriter::finish`] fails.
pub struct MsgWriter<'a> {
    buf: &'a mut Vec<u8>,
    def: &'static MsgDef,
    next: usize,
    bad: Option<&'static str>,
}

impl<'a> MsgWriter<'a> {
    /// Start a message (clears `buf`, writes the encapsulation header).
    pub fn new(buf: &'a mut Vec<u8>, def: &'static MsgDef) -> Self {
        buf.clear();
        buf.extend_from_slice(&HEADER);
        Self {
            buf,
            def,
            next: 0,
            bad: None,
        }
    }
    fn field(&mut self, ty: Ty) {
        match self.def.fields.get(self.next) {
            Some(x) if x.ty == ty => {}
            Some(x) => {
                self.bad.get_or_insert(x.name);
            }
            None => {
                self.bad.get_or_insert("(past the last field)");
            }
        }
        self.next += 1;
    }
    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }
    fn raw_u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    fn raw_str(&mut self, v: &str) {
        self.raw_u32(v.len() as u32 + 1);
        self.buf.extend_from_slice(v.as_bytes());
        self.buf.push(0);
    }
    fn raw_time(&mut self, unix_ns: u64) {
        let (s, n) = time_parts(unix_ns);
        self.raw_u32(s as u32);
        self.raw_u32(n);
    }
    /// `std_msgs/Header` with this stamp and an empty `frame_id`.
    pub fn header(&mut self, unix_ns: u64) -> &mut Self {
        self.field(Ty::Header);
        self.raw_time(unix_ns);
        self.raw_str("");
        self
    }
    /// `builtin_interfaces/Time`.
    pub fn time(&mut self, unix_ns: u64) -> &mut Self {
        self.field(Ty::Time);
        self.raw_time(unix_ns);
        self
    }
    /// `uint32`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.field(Ty::U32);
        self.raw_u32(v);
        self
    }
    fn eight(&mut self, ty: Ty, b: [u8; 8]) -> &mut Self {
        self.field(ty);
        self.align(8);
        self.buf.extend_from_slice(&b);
        self
    }
    /// `uint64`.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.eight(Ty::U64, v.to_le_bytes())
    }
    /// `int64`.
    pub fn i64(&mut self, v: i64) -> &mut Self {
        self.eight(Ty::I64, v.to_le_bytes())
    }
    /// `float64`.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.eight(Ty::F64, v.to_le_bytes())
    }
    /// `bool`.
    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.field(Ty::Bool);
        self.buf.push(v as u8);
        self
    }
    /// `string`.
    pub fn str(&mut self, v: &str) -> &mut Self {
        self.field(Ty::Str);
        self.raw_str(v);
        self
    }
    /// `float64[]`.
    pub fn f64s(&mut self, v: &[f64]) -> &mut Self {
        self.field(Ty::F64Seq);
        self.raw_u32(v.len() as u32);
        if !v.is_empty() {
            self.align(8);
        }
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
        self
    }
    /// `string[]` of `n` names `prefix0`, `prefix1`, … (written without allocating).
    pub fn numbered_names(&mut self, prefix: &str, n: usize) -> &mut Self {
        self.field(Ty::StrSeq);
        self.raw_u32(n as u32);
        let mut digits = [0u8; 20];
        for i in 0..n {
            let mut k = i;
            let mut d = digits.len();
            loop {
                d -= 1;
                digits[d] = b'0' + (k % 10) as u8;
                k /= 10;
                if k == 0 {
                    break;
                }
            }
            let len = prefix.len() + digits.len() - d;
            self.raw_u32(len as u32 + 1);
            self.buf.extend_from_slice(prefix.as_bytes());
            self.buf.extend_from_slice(&digits[d..]);
            self.buf.push(0);
        }
        self
    }
    /// Check that every field of the table was written, in order and with its type.
    pub fn finish(&self) -> Result<(), CdrError> {
        if let Some(name) = self.bad {
            return Err(CdrError(format!(
                "{}: field `{name}` written with another type than its schema's",
                self.def.name
            )));
        }
        if self.next != self.def.fields.len() {
            return Err(CdrError(format!(
                "{}: {} fields written, the schema has {}",
                self.def.name,
                self.next,
                self.def.fields.len()
            )));
        }
        Ok(())
    }
}

/// A decoding failure: what was expected at which byte offset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CdrError(pub String);

/// Decodes one message of a [`MsgDef`]; every read checks the table and the bounds.
pub struct MsgReader<'a> {
    data: &'a [u8],
    pos: usize,
    def: &'static MsgDef,
    next: usize,
}

impl<'a> MsgReader<'a> {
    /// Check the encapsulation header and start reading.
    pub fn new(data: &'a [u8], def: &'static MsgDef) -> Result<Self, CdrError> {
        if data.len() < 4 || data[..4] != HEADER {
            return Err(CdrError(format!(
                "{}: expected CDR little-endian header {:02x?}, found {:02x?}",
                def.name,
                HEADER,
                &data[..data.len().min(4)]
            )));
        }
        Ok(Self {
            data,
            pos: 4,
            def,
            next: 0,
        })
    }
    fn field(&mut self, ty: Ty) -> Result<&'static str, CdrError> {
        let x = self.def.fields.get(self.next).filter(|x| x.ty == ty);
        let x = x.ok_or_else(|| {
            CdrError(format!(
                "{}: decoder asked for a {} as field #{} (a bug: the table disagrees)",
                self.def.name,
                ty.msg_name(),
                self.next
            ))
        })?;
        self.next += 1;
        Ok(x.name)
    }
    fn take(&mut self, align: usize, n: usize, what: &str) -> Result<&'a [u8], CdrError> {
        while (self.pos - 4) % align != 0 {
            self.pos += 1;
        }
        let end = self.pos.saturating_add(n);
        let b = self.data.get(self.pos..end).ok_or_else(|| {
            CdrError(format!(
                "truncated: field `{what}` needs bytes {}..{end}, message has {}",
                self.pos,
                self.data.len()
            ))
        })?;
        self.pos = end;
        Ok(b)
    }
    fn raw_u32(&mut self, what: &str) -> Result<u32, CdrError> {
        let b = self.take(4, 4, what)?;
        Ok(u32::from_le_bytes(b.try_into().expect("4 bytes")))
    }
    fn raw8(&mut self, what: &str) -> Result<[u8; 8], CdrError> {
        Ok(self.take(8, 8, what)?.try_into().expect("8 bytes"))
    }
    fn raw_str(&mut self, what: &str) -> Result<String, CdrError> {
        let n = self.raw_u32(what)? as usize;
        let b = self.take(1, n, what)?;
        match b.split_last() {
            Some((0, s)) => String::from_utf8(s.to_vec())
                .map_err(|_| CdrError(format!("field `{what}`: not UTF-8"))),
            _ => Err(CdrError(format!(
                "field `{what}`: string without its terminating NUL"
            ))),
        }
    }
    fn raw_time(&mut self, what: &str) -> Result<u64, CdrError> {
        let s = self.raw_u32(what)? as i32;
        let n = self.raw_u32(what)?;
        if s < 0 || n >= 1_000_000_000 {
            return Err(CdrError(format!(
                "field `{what}`: time {s} s {n} ns out of range"
            )));
        }
        Ok(s as u64 * 1_000_000_000 + n as u64)
    }
    /// `std_msgs/Header`: the stamp \[UNIX ns\] (`frame_id` is read and dropped).
    pub fn header(&mut self) -> Result<u64, CdrError> {
        let w = self.field(Ty::Header)?;
        let t = self.raw_time(w)?;
        self.raw_str(w)?;
        Ok(t)
    }
    /// `builtin_interfaces/Time` \[UNIX ns\].
    pub fn time(&mut self) -> Result<u64, CdrError> {
        let w = self.field(Ty::Time)?;
        self.raw_time(w)
    }
    /// `uint32`.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        let w = self.field(Ty::U32)?;
        self.raw_u32(w)
    }
    /// `uint64`.
    pub fn u64(&mut self) -> Result<u64, CdrError> {
        let w = self.field(Ty::U64)?;
        Ok(u64::from_le_bytes(self.raw8(w)?))
    }
    /// `int64`.
    pub fn i64(&mut self) -> Result<i64, CdrError> {
        let w = self.field(Ty::I64)?;
        Ok(i64::from_le_bytes(self.raw8(w)?))
    }
    /// `float64`.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        let w = self.field(Ty::F64)?;
        Ok(f64::from_le_bytes(self.raw8(w)?))
    }
    /// `bool`.
    pub fn bool(&mut self) -> Result<bool, CdrError> {
        let w = self.field(Ty::Bool)?;
        match self.take(1, 1, w)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(CdrError(format!(
                "field `{w}`: expected bool 0 or 1, found {v}"
            ))),
        }
    }
    /// `string`.
    pub fn str(&mut self) -> Result<String, CdrError> {
        let w = self.field(Ty::Str)?;
        self.raw_str(w)
    }
    /// `float64[]`; its length must be one of `lens`.
    pub fn f64s(&mut self, lens: &[usize]) -> Result<Vec<f64>, CdrError> {
        let w = self.field(Ty::F64Seq)?;
        let n = self.raw_u32(w)? as usize;
        if !lens.contains(&n) {
            return Err(CdrError(format!(
                "field `{w}`: {n} entries, expected {lens:?}"
            )));
        }
        if n == 0 {
            return Ok(Vec::new());
        }
        let b = self.take(8, n * 8, w)?;
        Ok(b.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect())
    }
    /// `string[]` of exactly `n` entries.
    pub fn strs(&mut self, n: usize) -> Result<Vec<String>, CdrError> {
        let w = self.field(Ty::StrSeq)?;
        let k = self.raw_u32(w)? as usize;
        if k != n {
            return Err(CdrError(format!("field `{w}`: {k} entries, expected {n}")));
        }
        (0..n).map(|_| self.raw_str(w)).collect()
    }
    /// Fail unless every field of the table was read and no bytes are left over (trailing
    /// padding to 8 bytes is allowed). Fields appended by a newer writer are an error naming
    /// the type: this reader does not know them.
    pub fn finish(&self) -> Result<(), CdrError> {
        if self.next != self.def.fields.len() {
            return Err(CdrError(format!(
                "{}: {} fields decoded, the schema has {}",
                self.def.name,
                self.next,
                self.def.fields.len()
            )));
        }
        let left = self.data.len() - self.pos;
        if left >= 8 || self.data[self.pos..].iter().any(|b| *b != 0) {
            return Err(CdrError(format!(
                "{}: {left} trailing bytes (message longer than its schema)",
                self.def.name
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_message_round_trips_through_its_table() {
        let mut buf = Vec::new();
        for def in MESSAGES {
            // write one value per field, in table order, then read it back by the table
            let mut w = MsgWriter::new(&mut buf, def);
            for (i, x) in def.fields.iter().enumerate() {
                match x.ty {
                    Ty::Bool => w.bool(i % 2 == 1),
                    Ty::I32 | Ty::U32 => w.u32(i as u32),
                    Ty::I64 => w.i64(-(i as i64)),
                    Ty::U64 => w.u64(i as u64),
                    Ty::F64 => w.f64(i as f64 + 0.5),
                    Ty::Str => w.str("ab"),
                    Ty::F64Seq => w.f64s(&[1.0, -2.0]),
                    Ty::StrSeq => w.numbered_names("j", 11),
                    Ty::Time => w.time(1_700_000_000_123_456_789),
                    Ty::Header => w.header(5_000_000_001),
                };
            }
            w.finish().unwrap();
            let mut r = MsgReader::new(&buf, def).unwrap();
            for (i, x) in def.fields.iter().enumerate() {
                match x.ty {
                    Ty::Bool => assert_eq!(r.bool().unwrap(), i % 2 == 1),
                    Ty::U32 => assert_eq!(r.u32().unwrap(), i as u32),
                    Ty::I32 => unreachable!("no int32 field outside Time"),
                    Ty::I64 => assert_eq!(r.i64().unwrap(), -(i as i64)),
                    Ty::U64 => assert_eq!(r.u64().unwrap(), i as u64),
                    Ty::F64 => assert_eq!(r.f64().unwrap(), i as f64 + 0.5),
                    Ty::Str => assert_eq!(r.str().unwrap(), "ab"),
                    Ty::F64Seq => assert_eq!(r.f64s(&[2]).unwrap(), vec![1.0, -2.0]),
                    Ty::StrSeq => {
                        let names = r.strs(11).unwrap();
                        assert_eq!(names[0], "j0");
                        assert_eq!(names[10], "j10");
                    }
                    Ty::Time => assert_eq!(r.time().unwrap(), 1_700_000_000_123_456_789),
                    Ty::Header => assert_eq!(r.header().unwrap(), 5_000_000_001),
                }
            }
            r.finish().unwrap();
        }
    }

    #[test]
    fn a_write_out_of_table_order_is_refused() {
        let mut buf = Vec::new();
        let mut w = MsgWriter::new(&mut buf, &EVENT);
        w.header(0).f64(1.0); // `tick` is a uint64
        let e = w.finish().unwrap_err();
        assert!(e.0.contains("`tick`"), "{e:?}");
        let mut w = MsgWriter::new(&mut buf, &EVENT);
        w.header(0);
        assert!(w.finish().unwrap_err().0.contains("fields written"));
    }

    #[test]
    fn truncated_and_malformed_messages_are_named() {
        let mut buf = Vec::new();
        MsgWriter::new(&mut buf, &EVENT)
            .header(7)
            .u64(3)
            .f64(0.25)
            .str("loop")
            .str("stall")
            .f64(1.0);
        let mut r = MsgReader::new(&buf[..buf.len() - 3], &EVENT).unwrap();
        r.header().unwrap();
        r.u64().unwrap();
        r.f64().unwrap();
        r.str().unwrap();
        r.str().unwrap();
        assert!(r.f64().unwrap_err().0.contains("`value`"));
        assert!(MsgReader::new(&[1, 2, 3], &EVENT).is_err());
        // a string length running past the end
        let mut bad = buf.clone();
        bad[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        let mut r = MsgReader::new(&bad, &EVENT).unwrap();
        assert!(r.header().unwrap_err().0.contains("truncated"));
    }

    #[test]
    fn schema_text_lists_fields_and_dependencies_in_rosbag2_form() {
        let s = ENERGY.schema_text();
        assert!(s.starts_with("# The energy ledger"));
        assert!(s.contains("\nstd_msgs/Header header  #"));
        assert!(s.contains(&format!("\n{}\nMSG: std_msgs/Header\n", "=".repeat(80))));
        assert!(s.contains("MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"));
        assert_eq!(s.matches("MSG: ").count(), 2);
        assert_eq!(TIMING.schema_text().matches("MSG: ").count(), 2);
    }
}
