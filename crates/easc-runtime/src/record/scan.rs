//! A forward scan of an MCAP file that checks every bound and CRC, and recovers the complete
//! records of a file that was cut short.
//!
//! The file is read with a size limit. Every length field is checked against the bytes that
//! remain (of the file, the record or the chunk) before anything is allocated or sliced, so a
//! forged or bit-flipped length is an error naming the file and the byte offset, never a huge
//! allocation. Chunk CRCs, the data-section CRC and the summary CRC are verified where the writer
//! stored them (0 = not computed, per the MCAP specification).
//!
//! A file that does not end with the MCAP magic was cut (kill -9, a full disk, truncation): the
//! scan stops at the first record that does not fit in the file and reports what was lost. A
//! file that does end with the magic is complete, so a record overrunning it is corruption.

use crate::error::{Result, RuntimeError};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;
use std::rc::Rc;

/// The MCAP magic that opens and closes a file.
pub(crate) const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Limits of [`scan`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// Largest file read \[bytes\].
    pub max_file_bytes: u64,
    /// Largest decompressed chunk \[bytes\].
    pub max_chunk_bytes: u64,
    /// Largest sum of decompressed chunks \[bytes\] (bounds the memory of what is read back).
    pub max_decompressed_bytes: u64,
}

/// Default [`ReadLimits::max_file_bytes`]: 1 GiB.
pub const DEFAULT_MAX_FILE_BYTES: u64 = 1 << 30;

impl Default for ReadLimits {
    fn default() -> Self {
        Self {
            max_file_bytes: DEFAULT_MAX_FILE_BYTES,
            max_chunk_bytes: 256 << 20,
            max_decompressed_bytes: 8 * DEFAULT_MAX_FILE_BYTES,
        }
    }
}

impl ReadLimits {
    /// The default limits with another file-size limit (decompressed total 8× the file limit).
    pub fn with_max_file_bytes(max_file_bytes: u64) -> Self {
        Self {
            max_file_bytes,
            max_decompressed_bytes: max_file_bytes.saturating_mul(8),
            ..Self::default()
        }
    }
}

/// How much of a file was read, and what was lost if it was cut short.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Integrity {
    /// Size of the file \[bytes\].
    pub file_bytes: u64,
    /// The file ends with a footer and the closing magic (not cut).
    pub complete: bool,
    /// The whole data section is present (its data-end record was read): a file cut only in
    /// its summary section (indexes) lost no data.
    pub data_complete: bool,
    /// Complete chunks read.
    pub chunks: u64,
    /// Messages read (all topics).
    pub messages: u64,
    /// Byte offset of the first record that does not fit in the file (a cut file), else `None`.
    pub cut_at: Option<u64>,
    /// What the cut record was, e.g. `chunk declaring 482113 bytes, 3920 present`.
    pub cut_record: Option<String>,
    /// Bytes after the last complete record, lost (0 for a complete file).
    pub bytes_lost: u64,
    /// Messages read from the complete chunks but discarded because their loop tick was not
    /// complete (the rest of the tick was in the part that was lost).
    pub messages_discarded: u64,
    /// The data-section CRC was stored and verified.
    pub data_crc_verified: bool,
}

impl Integrity {
    /// One line saying what was lost (for warnings), or `None` when no data was lost.
    pub fn loss_line(&self) -> Option<String> {
        if self.data_complete {
            return None;
        }
        let at = self.cut_at?;
        Some(format!(
            "the file was cut at byte offset {at} of {} ({}): {} bytes lost; recovered {} complete chunks ({} messages){}; messages in the lost part: unknown",
            self.file_bytes,
            self.cut_record.as_deref().unwrap_or("?"),
            self.bytes_lost,
            self.chunks,
            self.messages,
            if self.messages_discarded > 0 {
                format!(", of which {} were discarded (loop ticks missing their other messages)", self.messages_discarded)
            } else {
                String::new()
            }
        ))
    }
    /// A file whose data is all there but whose summary section (indexes) was cut: one line
    /// saying so, else `None`.
    pub fn summary_cut_line(&self) -> Option<String> {
        match self.cut_at {
            Some(at) if self.data_complete => Some(format!(
                "the summary section (indexes) was cut at byte offset {at} of {}: all {} chunks of data are present",
                self.file_bytes, self.chunks
            )),
            _ => None,
        }
    }
    /// As JSON.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "file_bytes": self.file_bytes,
            "complete": self.complete,
            "data_complete": self.data_complete,
            "chunks": self.chunks,
            "messages": self.messages,
            "cut_at_offset": self.cut_at,
            "cut_record": self.cut_record,
            "bytes_lost": self.bytes_lost,
            "messages_discarded": self.messages_discarded,
            "data_crc_verified": self.data_crc_verified,
        })
    }
}

/// A schema as the scan knows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct SchemaInfo {
    pub name: String,
    pub encoding: String,
}

/// A channel as the scan knows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ChannelInfo {
    pub topic: String,
    pub message_encoding: String,
    pub schema: Option<Rc<SchemaInfo>>,
}

/// One message handed to the caller of [`scan`].
pub(crate) struct Msg<'a> {
    pub channel: &'a ChannelInfo,
    pub sequence: u32,
    pub log_time: u64,
    pub data: &'a [u8],
}

/// What [`scan`] found besides the messages.
#[derive(Debug, Default)]
pub(crate) struct ScanOut {
    pub integrity: Integrity,
    pub library: String,
    /// Metadata records: name → key/value pairs.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const METADATA: u8 = 0x0C;
    pub const DATA_END: u8 = 0x0F;
}

fn op_name(op: u8) -> &'static str {
    match op {
        0x01 => "header",
        0x02 => "footer",
        0x03 => "schema",
        0x04 => "channel",
        0x05 => "message",
        0x06 => "chunk",
        0x07 => "message index",
        0x08 => "chunk index",
        0x09 => "attachment",
        0x0A => "attachment index",
        0x0B => "statistics",
        0x0C => "metadata",
        0x0D => "metadata index",
        0x0E => "summary offset",
        0x0F => "data end",
        _ => "unknown",
    }
}

/// A bounded little-endian reader over one record's content; errors carry the absolute offset.
struct Cur<'a> {
    b: &'a [u8],
    pos: usize,
    /// Absolute file offset of `b[0]` (for chunk contents: the chunk's offset, see `inner`).
    base: u64,
    /// Inside a decompressed chunk: the chunk's file offset (offsets are then relative).
    inner: Option<u64>,
}

impl<'a> Cur<'a> {
    fn at(&self) -> String {
        match self.inner {
            None => format!("byte offset {}", self.base + self.pos as u64),
            Some(c) => format!(
                "byte {} of the decompressed chunk at byte offset {c}",
                self.base + self.pos as u64
            ),
        }
    }
    fn take(&mut self, n: u64, what: &str) -> std::result::Result<&'a [u8], String> {
        let left = (self.b.len() - self.pos) as u64;
        if n > left {
            return Err(format!(
                "{what} declares {n} bytes at {}, only {left} remain in its record",
                self.at()
            ));
        }
        let s = &self.b[self.pos..self.pos + n as usize];
        self.pos += n as usize;
        Ok(s)
    }
    fn u16(&mut self, what: &str) -> std::result::Result<u16, String> {
        Ok(u16::from_le_bytes(
            self.take(2, what)?.try_into().unwrap_or_default(),
        ))
    }
    fn u32(&mut self, what: &str) -> std::result::Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4, what)?.try_into().unwrap_or_default(),
        ))
    }
    fn u64(&mut self, what: &str) -> std::result::Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8, what)?.try_into().unwrap_or_default(),
        ))
    }
    fn string(&mut self, what: &str) -> std::result::Result<String, String> {
        let n = self.u32(what)?;
        let at = self.at();
        let b = self.take(n as u64, what)?;
        String::from_utf8(b.to_vec()).map_err(|_| format!("{what} at {at} is not UTF-8"))
    }
    fn bytes32(&mut self, what: &str) -> std::result::Result<&'a [u8], String> {
        let n = self.u32(what)?;
        self.take(n as u64, what)
    }
    fn rest(&mut self) -> &'a [u8] {
        let s = &self.b[self.pos..];
        self.pos = self.b.len();
        s
    }
}

/// Read `path`, at most `limits.max_file_bytes` (a larger file, or a special file that never
/// ends such as `/dev/zero`, is refused naming the limit).
pub(crate) fn read_limited(path: &Path, limits: &ReadLimits) -> Result<Vec<u8>> {
    let mut f =
        std::fs::File::open(path).map_err(|e| RuntimeError::io("read recording", path, e))?;
    let meta = f
        .metadata()
        .map_err(|e| RuntimeError::io("read recording", path, e))?;
    if meta.is_file() && meta.len() > limits.max_file_bytes {
        return Err(RuntimeError::malformed(
            path,
            format!(
                "{} bytes, larger than the limit of {} bytes for a recording (raise it with --max-bytes)",
                meta.len(),
                limits.max_file_bytes
            ),
        ));
    }
    // the magic first: a device or pipe that is not MCAP (/dev/zero) is refused at once
    let mut bytes = vec![0u8; 8];
    let mut got = 0;
    while got < 8 {
        match f.read(&mut bytes[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(RuntimeError::io("read recording", path, e)),
        }
    }
    bytes.truncate(got);
    if !MAGIC.starts_with(&bytes) {
        return Err(RuntimeError::malformed(
            path,
            "not an MCAP file: no MCAP magic at byte offset 0",
        ));
    }
    f.take(
        limits
            .max_file_bytes
            .saturating_sub(got as u64)
            .saturating_add(1),
    )
    .read_to_end(&mut bytes)
    .map_err(|e| RuntimeError::io("read recording", path, e))?;
    if bytes.len() as u64 > limits.max_file_bytes {
        return Err(RuntimeError::malformed(
            path,
            format!(
                "larger than the limit of {} bytes for a recording (read refused at byte offset {}; raise it with --max-bytes)",
                limits.max_file_bytes, limits.max_file_bytes
            ),
        ));
    }
    Ok(bytes)
}

struct State<'p> {
    path: &'p Path,
    schemas: BTreeMap<u16, Rc<SchemaInfo>>,
    channels: BTreeMap<u16, ChannelInfo>,
    decompressed: u64,
}

impl State<'_> {
    fn bad(&self, detail: String) -> RuntimeError {
        RuntimeError::malformed(self.path, detail)
    }

    /// Schema, channel and message records, at the top level or inside a chunk.
    fn data_record(
        &mut self,
        opcode: u8,
        c: &mut Cur<'_>,
        out: &mut ScanOut,
        on_msg: &mut dyn FnMut(&Msg<'_>) -> Result<()>,
    ) -> Result<()> {
        let at = c.at();
        match opcode {
            op::SCHEMA => {
                let id = c.u16("schema id").map_err(|e| self.bad(e))?;
                let name = c.string("schema name").map_err(|e| self.bad(e))?;
                let encoding = c.string("schema encoding").map_err(|e| self.bad(e))?;
                c.bytes32("schema data").map_err(|e| self.bad(e))?;
                let s = Rc::new(SchemaInfo { name, encoding });
                if let Some(old) = self.schemas.get(&id) {
                    if **old != *s {
                        return Err(self.bad(format!(
                            "schema {id} at {at} redefines an earlier schema with the same id"
                        )));
                    }
                } else {
                    self.schemas.insert(id, s);
                }
            }
            op::CHANNEL => {
                let id = c.u16("channel id").map_err(|e| self.bad(e))?;
                let schema_id = c.u16("channel schema id").map_err(|e| self.bad(e))?;
                let topic = c.string("channel topic").map_err(|e| self.bad(e))?;
                let message_encoding = c
                    .string("channel message encoding")
                    .map_err(|e| self.bad(e))?;
                c.bytes32("channel metadata").map_err(|e| self.bad(e))?;
                let schema = if schema_id == 0 {
                    None
                } else {
                    Some(self.schemas.get(&schema_id).cloned().ok_or_else(|| {
                        self.bad(format!("channel {id} ({topic}) at {at} refers to schema {schema_id}, not defined before it"))
                    })?)
                };
                let ch = ChannelInfo {
                    topic,
                    message_encoding,
                    schema,
                };
                if let Some(old) = self.channels.get(&id) {
                    if *old != ch {
                        return Err(self.bad(format!(
                            "channel {id} at {at} redefines an earlier channel with the same id"
                        )));
                    }
                } else {
                    self.channels.insert(id, ch);
                }
            }
            op::MESSAGE => {
                let channel_id = c.u16("message channel id").map_err(|e| self.bad(e))?;
                let sequence = c.u32("message sequence").map_err(|e| self.bad(e))?;
                let log_time = c.u64("message log time").map_err(|e| self.bad(e))?;
                c.u64("message publish time").map_err(|e| self.bad(e))?;
                let data = c.rest();
                let channel = self.channels.get(&channel_id).ok_or_else(|| {
                    self.bad(format!(
                        "message at {at} refers to channel {channel_id}, not defined before it"
                    ))
                })?;
                out.integrity.messages += 1;
                on_msg(&Msg {
                    channel,
                    sequence,
                    log_time,
                    data,
                })
                .map_err(|e| match e {
                    RuntimeError::Malformed { path, detail } => RuntimeError::Malformed {
                        path,
                        detail: format!("{detail} (message at {at})"),
                    },
                    other => other,
                })?;
            }
            _ => {} // other records are skipped (the specification allows unknown opcodes)
        }
        Ok(())
    }

    fn chunk(
        &mut self,
        offset: u64,
        content: &[u8],
        limits: &ReadLimits,
        out: &mut ScanOut,
        on_msg: &mut dyn FnMut(&Msg<'_>) -> Result<()>,
    ) -> Result<()> {
        let mut c = Cur {
            b: content,
            pos: 0,
            base: offset + 9,
            inner: None,
        };
        let e = |s: String| {
            RuntimeError::malformed(self.path, format!("chunk at byte offset {offset}: {s}"))
        };
        c.u64("message start time").map_err(e)?;
        c.u64("message end time").map_err(e)?;
        let size = c.u64("uncompressed size").map_err(e)?;
        let crc = c.u32("uncompressed crc").map_err(e)?;
        let compression = c.string("compression").map_err(e)?;
        let n = c.u64("compressed size").map_err(e)?;
        let records = c.take(n, "compressed records").map_err(e)?;
        if size > limits.max_chunk_bytes {
            return Err(e(format!(
                "declares {size} bytes uncompressed, more than the limit of {} bytes per chunk",
                limits.max_chunk_bytes
            )));
        }
        self.decompressed = self.decompressed.saturating_add(size);
        if self.decompressed > limits.max_decompressed_bytes {
            return Err(e(format!(
                "the chunks so far decompress to {} bytes, more than the limit of {} bytes",
                self.decompressed, limits.max_decompressed_bytes
            )));
        }
        let owned;
        let data: &[u8] = match compression.as_str() {
            "" => records,
            "zstd" => {
                // streamed into a vector that grows with what really comes out (never trusting
                // `size` for an allocation), and never past `size + 1` bytes
                let mut v = Vec::new();
                let dec = zstd::stream::read::Decoder::with_buffer(records)
                    .map_err(|x| e(format!("zstd: {x}")))?;
                dec.take(size + 1)
                    .read_to_end(&mut v)
                    .map_err(|x| e(format!("zstd data does not decompress: {x}")))?;
                owned = v;
                &owned
            }
            other => {
                return Err(e(format!(
                    "compression `{other}` is not supported (only zstd and none)"
                )))
            }
        };
        if data.len() as u64 != size {
            return Err(e(format!(
                "decompresses to {} bytes, its header says {size}",
                if data.len() as u64 > size {
                    format!("more than {size}")
                } else {
                    data.len().to_string()
                }
            )));
        }
        if crc != 0 {
            let got = crc32fast::hash(data);
            if got != crc {
                return Err(e(format!(
                    "CRC mismatch: stored {crc:#010x}, computed {got:#010x} (the chunk is corrupt)"
                )));
            }
        }
        let mut c = Cur {
            b: data,
            pos: 0,
            base: 0,
            inner: Some(offset),
        };
        while c.pos < data.len() {
            let opcode = c.take(1, "record opcode").map_err(|s| self.bad(s))?[0];
            let len = c.u64("record length").map_err(|s| self.bad(s))?;
            let body_at = c.pos as u64;
            let body = c.take(len, op_name(opcode)).map_err(|s| self.bad(s))?;
            let mut r = Cur {
                b: body,
                pos: 0,
                base: body_at,
                inner: Some(offset),
            };
            self.data_record(opcode, &mut r, out, on_msg)?;
        }
        out.integrity.chunks += 1;
        Ok(())
    }
}

/// Scan the bytes of a file (`path` names it in errors), calling `on_msg` for every message in
/// file order. Corruption is an error naming the file and the byte offset; a cut file is scanned
/// up to its last complete record and [`Integrity::cut_at`] says where it was cut.
pub(crate) fn scan_bytes(
    path: &Path,
    bytes: &[u8],
    limits: &ReadLimits,
    on_msg: &mut dyn FnMut(&Msg<'_>) -> Result<()>,
) -> Result<ScanOut> {
    let len = bytes.len() as u64;
    let mut out = ScanOut::default();
    out.integrity.file_bytes = len;
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err(RuntimeError::malformed(
            path,
            if MAGIC.starts_with(bytes) {
                format!("the file was cut at byte offset {len}, inside the MCAP magic: nothing to recover")
            } else {
                "not an MCAP file: no MCAP magic at byte offset 0".to_string()
            },
        ));
    }
    let closed = bytes.len() >= 16 + 9 && &bytes[bytes.len() - 8..] == MAGIC;
    let mut st = State {
        path,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        decompressed: 0,
    };
    let mut pos: u64 = 8;
    let mut data_end = false;
    let mut summary_start = None;
    loop {
        let left = len - pos;
        if left == 0 || left < 9 {
            // no footer: the file was cut (a closed file ends with its footer, below)
            if closed {
                return Err(st.bad(format!("record at byte offset {pos}: {left} bytes left, no room for a record header, yet the file ends with the MCAP magic (corrupt)")));
            }
            out.integrity.cut_at = Some(pos);
            out.integrity.bytes_lost = left;
            out.integrity.cut_record = Some(if left > 0 {
                format!("a record header with {left} of 9 bytes")
            } else {
                "no footer: the file ends after a complete record".to_string()
            });
            break;
        }
        let p = pos as usize;
        let opcode = bytes[p];
        let rlen = u64::from_le_bytes(bytes[p + 1..p + 9].try_into().unwrap_or_default());
        if rlen > left - 9 {
            if closed {
                return Err(st.bad(format!(
                    "{} record at byte offset {pos} declares {rlen} bytes, only {} remain in the file (corrupt length)",
                    op_name(opcode),
                    left - 9
                )));
            }
            out.integrity.cut_at = Some(pos);
            out.integrity.bytes_lost = left;
            out.integrity.cut_record = Some(format!(
                "{} record declaring {rlen} bytes, {} present",
                op_name(opcode),
                left - 9
            ));
            break;
        }
        let content = &bytes[p + 9..p + 9 + rlen as usize];
        let mut c = Cur {
            b: content,
            pos: 0,
            base: pos + 9,
            inner: None,
        };
        if pos == 8 && opcode != op::HEADER {
            return Err(st.bad(format!("byte offset 8: the first record is a {} record (opcode {opcode:#04x}), not a header", op_name(opcode))));
        }
        match opcode {
            op::HEADER => {
                if pos != 8 {
                    return Err(st.bad(format!("a second header record at byte offset {pos}")));
                }
                c.string("profile").map_err(|e| st.bad(e))?;
                out.library = c.string("library").map_err(|e| st.bad(e))?;
            }
            op::FOOTER => {
                let s_start = c.u64("summary start").map_err(|e| st.bad(e))?;
                c.u64("summary offset start").map_err(|e| st.bad(e))?;
                let crc = c.u32("summary crc").map_err(|e| st.bad(e))?;
                let end = pos + 9 + rlen;
                let rest = &bytes[end as usize..];
                // a file cut inside its closing magic is cut, not corrupt
                let cut_magic = !closed && rest.len() < 8 && MAGIC.starts_with(rest);
                if !cut_magic && rest != MAGIC {
                    return Err(st.bad(format!(
                        "footer at byte offset {pos} is followed by {} bytes instead of the closing MCAP magic",
                        len - end
                    )));
                }
                if s_start != 0 && crc != 0 {
                    if summary_start != Some(s_start) {
                        return Err(st.bad(format!(
                            "footer at byte offset {pos}: summary start {s_start} is not the end of the data-end record ({})",
                            summary_start.map_or("no data-end record".to_string(), |s| format!("byte offset {s}"))
                        )));
                    }
                    // CRC of the summary section up to and including the summary offset start
                    let got = crc32fast::hash(&bytes[s_start as usize..p + 9 + 16]);
                    if got != crc {
                        return Err(st.bad(format!("summary section at byte offset {s_start}: CRC mismatch: stored {crc:#010x}, computed {got:#010x} (corrupt)")));
                    }
                }
                out.integrity.data_complete = data_end;
                if cut_magic {
                    out.integrity.cut_at = Some(end);
                    out.integrity.bytes_lost = rest.len() as u64;
                    out.integrity.cut_record =
                        Some(format!("the closing magic with {} of 8 bytes", rest.len()));
                } else {
                    out.integrity.complete = true;
                }
                break;
            }
            op::DATA_END => {
                let crc = c.u32("data section crc").map_err(|e| st.bad(e))?;
                if crc != 0 {
                    let got = crc32fast::hash(&bytes[..p]);
                    if got != crc {
                        return Err(st.bad(format!("data section (byte offsets 0..{pos}): CRC mismatch: stored {crc:#010x}, computed {got:#010x} (corrupt)")));
                    }
                    out.integrity.data_crc_verified = true;
                }
                data_end = true;
                out.integrity.data_complete = true;
                summary_start = Some(pos + 9 + rlen);
            }
            _ if data_end => {} // summary section: repeats schemas, channels, indexes
            op::CHUNK => st.chunk(pos, content, limits, &mut out, on_msg)?,
            op::METADATA => {
                let name = c.string("metadata name").map_err(|e| st.bad(e))?;
                let map = c.bytes32("metadata map").map_err(|e| st.bad(e))?;
                let mut m = Cur {
                    b: map,
                    pos: 0,
                    base: c.base + c.pos as u64 - map.len() as u64,
                    inner: None,
                };
                let mut kv = BTreeMap::new();
                while m.pos < map.len() {
                    let k = m.string("metadata key").map_err(|e| st.bad(e))?;
                    let v = m.string("metadata value").map_err(|e| st.bad(e))?;
                    kv.insert(k, v);
                }
                out.metadata.insert(name, kv);
            }
            _ => st.data_record(opcode, &mut c, &mut out, on_msg)?,
        }
        pos += 9 + rlen;
    }
    Ok(out)
}
