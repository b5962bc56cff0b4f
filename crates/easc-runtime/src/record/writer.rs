use super::cdr::CdrWriter;
use super::{topics, EventRecord, LoopRecord, RunInfo, SequenceRecord};
use crate::error::{Result, RuntimeError};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// ros2msg schema texts for `N` degrees of freedom.
pub(crate) fn ros2_schemas(n: usize) -> [(&'static str, String); 5] {
    [
        (
            "easc_msgs/msg/Setpoint",
            format!(
                "# Setpoint used by the loop controller at one loop tick\nuint64 tick\nfloat64 t\nfloat64[{n}] position\nfloat64[{n}] velocity\nfloat64[{n}] x_model\nfloat64 rate\nfloat64 tau\nbool in_window\nbool fresh\n"
            ),
        ),
        (
            "easc_msgs/msg/PortSignal",
            format!(
                "# One signal of a power port at one loop tick; stamp = when sampled/applied [s since start]\nuint64 tick\nfloat64 t\nfloat64 stamp\nfloat64[{n}] value\n"
            ),
        ),
        (
            "easc_msgs/msg/Scalar",
            "# One energy quantity at one loop tick [J]\nuint64 tick\nfloat64 t\nfloat64 value\n".into(),
        ),
        (
            "easc_msgs/msg/Budget",
            "# The energy budget booked at one loop tick: value [J], and exactly in attojoules\n# (1e-18 J) as the signed 128-bit value_aj_high * 2^64 + value_aj_low\nuint64 tick\nfloat64 t\nfloat64 value\nint64 value_aj_high\nuint64 value_aj_low\n".into(),
        ),
        (
            "easc_msgs/msg/Timing",
            "# Timing of one tick of a layer\nuint64 tick\nfloat64 t\nint64 wake_latency_ns\nint64 compute_ns\nuint64 skipped_before\nbool deadline_missed\nbool safe_mode\n".into(),
        ),
    ]
}

const EVENT_SCHEMA: &str = r#"{"type":"object","title":"easc event","properties":{"tick":{"type":"integer"},"t":{"type":"number","description":"s since start"},"layer":{"type":"string","enum":["loop","sequence"]},"kind":{"type":"string","enum":["deadline_miss","ticks_skipped","watchdog","tank_below_zero","tank_recovered","setpoint_starved","sequence_backpressure","stall"]},"value":{"type":"number"}},"required":["tick","t","layer","kind","value"]}"#;
const RUN_INFO_SCHEMA: &str = r#"{"type":"object","title":"easc run info","properties":{"format":{"type":"string"},"version":{"type":"integer"},"scenario":{"type":"string"},"dof":{"type":"integer"},"mode":{"type":"string"},"loop_period_s":{"type":"number"},"sequence_divider":{"type":"integer"},"tank_initial_J":{"type":"number"},"initial_feedback":{"type":"array","items":{"type":"number"}}},"required":["format","version","dof","loop_period_s","tank_initial_bits","initial_feedback_bits"]}"#;
const STATS_SCHEMA: &str = r#"{"type":"object","title":"easc run statistics","properties":{"loop":{"type":"object"},"sequence":{"type":"object"},"records_dropped":{"type":"integer"},"budget_sent_J":{"type":"number"},"budget_credited_J":{"type":"number"}}}"#;

struct Channels {
    setpoints: u16,
    steering: u16,
    feedback: u16,
    scalars: [u16; 5],
    timing_loop: u16,
    timing_seq: u16,
    events: u16,
    stats: u16,
}

/// Writes easc records to an MCAP file (zstd-compressed chunks). Used off the real-time
/// threads: by the executor's recorder thread, and directly by the simulation path.
pub struct McapSink<const N: usize> {
    w: mcap::Writer<BufWriter<File>>,
    ch: Channels,
    buf: Vec<u8>,
    start_unix_ns: u64,
    loop_seq: u32,
    seq_seq: u32,
    event_seq: u32,
    written: u64,
    path: PathBuf,
    /// The recording file (a second handle, to tell how much is on disk after an error).
    file: File,
    /// Uncompressed bytes in the open chunk (estimate: message data + record headers).
    chunk_bytes: u64,
    /// Chunks written and flushed to the file.
    chunks_flushed: u64,
    last_flush: Instant,
}

/// A chunk is closed and flushed to the file once it holds this many uncompressed bytes…
pub const CHUNK_BYTES: u64 = 1 << 20;
/// …or this long after the last flush: a recording cut by kill -9, a power cut of the process
/// or a full disk loses at most the open chunk.
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(250);

fn meta(pairs: &[(&str, &str)]) -> BTreeMap<String, String> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

impl<const N: usize> McapSink<N> {
    /// Create the file, register schemas and channels, write `/easc/run_info`.
    pub fn create(path: &Path, info: &RunInfo) -> Result<Self> {
        if info.dof != N {
            return Err(RuntimeError::InvalidSetting {
                name: "run_info.dof",
                value: info.dof.to_string(),
                expected: "the recorder's dimension",
            });
        }
        let file = File::create(path).map_err(|e| RuntimeError::io("create recording", path, e))?;
        let mk = |e: mcap::McapError| RuntimeError::io("write recording", path, e);
        let probe = file
            .try_clone()
            .map_err(|e| RuntimeError::io("create recording", path, e))?;
        // Chunks are built in memory and written whole (no placeholder headers patched by
        // seeking), closed by `maybe_flush` at tick boundaries: the file on disk is always a
        // sequence of complete records plus at most one partial record at its end.
        let mut w = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("easc-runtime ", env!("CARGO_PKG_VERSION")))
            .compression_threads(0)
            .compression_level(1)
            .disable_seeking(true)
            .chunk_size(None)
            .create(BufWriter::with_capacity(1 << 16, file))
            .map_err(mk)?;
        let schemas = ros2_schemas(N);
        let mut ids = [0u16; 5];
        for (i, (name, text)) in schemas.iter().enumerate() {
            ids[i] = w.add_schema(name, "ros2msg", text.as_bytes()).map_err(mk)?;
        }
        let [sp, port, scalar, budget, timing] = ids;
        let ev = w
            .add_schema("easc.Event", "jsonschema", EVENT_SCHEMA.as_bytes())
            .map_err(mk)?;
        let ri = w
            .add_schema("easc.RunInfo", "jsonschema", RUN_INFO_SCHEMA.as_bytes())
            .map_err(mk)?;
        let st = w
            .add_schema("easc.Stats", "jsonschema", STATS_SCHEMA.as_bytes())
            .map_err(mk)?;
        let cdr = "cdr";
        let mut add = |schema: u16, topic: &str, enc: &str, m: &[(&str, &str)]| {
            w.add_channel(schema, topic, enc, &meta(m)).map_err(mk)
        };
        let run_info = add(ri, topics::RUN_INFO, "json", &[])?;
        let ch = Channels {
            setpoints: add(sp, topics::SETPOINTS, cdr, &[("unit", "m")])?,
            steering: add(
                port,
                topics::STEERING,
                cdr,
                &[("quantity", "force"), ("unit", "N")],
            )?,
            feedback: add(
                port,
                topics::FEEDBACK,
                cdr,
                &[("quantity", "position"), ("unit", "m")],
            )?,
            scalars: [
                add(budget, topics::DH_BUDGET, cdr, &[("unit", "J")])?,
                add(scalar, topics::DH_EX, cdr, &[("unit", "J")])?,
                add(scalar, topics::E_TANK, cdr, &[("unit", "J")])?,
                add(scalar, topics::E_KIN, cdr, &[("unit", "J")])?,
                add(scalar, topics::E_POT, cdr, &[("unit", "J")])?,
            ],
            timing_loop: add(timing, topics::TIMING_LOOP, cdr, &[("unit", "ns")])?,
            timing_seq: add(timing, topics::TIMING_SEQUENCE, cdr, &[("unit", "ns")])?,
            events: add(ev, topics::EVENTS, "json", &[])?,
            stats: add(st, topics::STATS, "json", &[])?,
        };
        let mut s = Self {
            w,
            ch,
            buf: Vec::with_capacity(256),
            start_unix_ns: info.start_unix_ns,
            loop_seq: 0,
            seq_seq: 0,
            event_seq: 0,
            written: 0,
            path: path.to_path_buf(),
            file: probe,
            chunk_bytes: 0,
            chunks_flushed: 0,
            last_flush: Instant::now(),
        };
        let data = serde_json::to_vec(&info.to_json()).expect("json");
        s.put(run_info, 0, 0, &data)?;
        // schemas, channels and the run info on disk at once: any later cut keeps them
        s.flush_chunk()?;
        Ok(s)
    }

    /// An I/O error naming the file and what stays readable.
    fn write_error(&self, operation: &'static str, e: &dyn std::error::Error) -> RuntimeError {
        let on_disk = self.file.metadata().map(|m| m.len()).ok();
        // the OS error (e.g. "No space left on device") is the source of the library's error
        let mut why = e.to_string();
        let mut src = e.source();
        while let Some(x) = src {
            why += &format!(": {x}");
            src = x.source();
        }
        RuntimeError::io(
            operation,
            &self.path,
            format!(
                "{why}; kept: every chunk written before the error (at least {} chunks, {} bytes on disk), readable with `easc log summary` (the rest of the run is not recorded)",
                self.chunks_flushed,
                on_disk.map_or("?".into(), |n| n.to_string())
            ),
        )
    }

    /// Close the open chunk and write it to the file.
    fn flush_chunk(&mut self) -> Result<()> {
        if let Err(e) = self.w.flush() {
            return Err(self.write_error("write recording", &e));
        }
        self.chunks_flushed += 1;
        self.chunk_bytes = 0;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Called after each complete tick / record: flush when the chunk is full or old enough.
    fn maybe_flush(&mut self) -> Result<()> {
        if self.chunk_bytes >= CHUNK_BYTES
            || (self.chunk_bytes > 0 && self.last_flush.elapsed() >= FLUSH_INTERVAL)
        {
            self.flush_chunk()?;
        }
        Ok(())
    }

    /// Chunks written to the file so far.
    pub fn chunks_flushed(&self) -> u64 {
        self.chunks_flushed
    }

    /// Messages handed to the writer so far.
    pub fn messages_written(&self) -> u64 {
        self.written
    }

    fn put(&mut self, channel_id: u16, sequence: u32, rel_ns: u64, data: &[u8]) -> Result<()> {
        let t = self.start_unix_ns.saturating_add(rel_ns);
        let r = self.w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id,
                sequence,
                log_time: t,
                publish_time: t,
            },
            data,
        );
        if let Err(e) = r {
            return Err(self.write_error("write recording", &e));
        }
        self.written += 1;
        // opcode, length, channel, sequence, two times
        self.chunk_bytes += 9 + 22 + data.len() as u64;
        Ok(())
    }

    fn put_buf(&mut self, channel_id: u16, sequence: u32, rel_ns: u64) -> Result<()> {
        let data = core::mem::take(&mut self.buf);
        let r = self.put(channel_id, sequence, rel_ns, &data);
        self.buf = data;
        r
    }

    /// Write one loop tick: setpoints, steering, feedback, the five energy scalars and the loop
    /// timing (nine messages, all with the same MCAP sequence number = index of the tick in the
    /// run).
    pub fn write_loop(&mut self, r: &LoopRecord<N>) -> Result<()> {
        let seq = self.loop_seq;
        let at = r.feedback_stamp_ns;
        CdrWriter::new(&mut self.buf)
            .u64(r.tick)
            .f64(r.t)
            .f64s(&r.setpoint)
            .f64s(&r.setpoint_velocity)
            .f64s(&r.x_model)
            .f64(r.rate)
            .f64(r.tau)
            .bool(r.in_window)
            .bool(r.fresh);
        self.put_buf(self.ch.setpoints, seq, at)?;
        CdrWriter::new(&mut self.buf)
            .u64(r.tick)
            .f64(r.t)
            .f64(r.steering_stamp_ns as f64 * 1e-9)
            .f64s(&r.steering);
        self.put_buf(self.ch.steering, seq, r.steering_stamp_ns)?;
        CdrWriter::new(&mut self.buf)
            .u64(r.tick)
            .f64(r.t)
            .f64(r.feedback_stamp_ns as f64 * 1e-9)
            .f64s(&r.feedback);
        self.put_buf(self.ch.feedback, seq, at)?;
        let aj = r
            .dh_budget_aj
            .unwrap_or_else(|| easc_core::energy::to_attojoules(r.dh_budget));
        CdrWriter::new(&mut self.buf)
            .u64(r.tick)
            .f64(r.t)
            .f64(r.dh_budget)
            .i64((aj >> 64) as i64)
            .u64(aj as u64);
        self.put_buf(self.ch.scalars[0], seq, at)?;
        let values = [r.dh_ex, r.e_tank, r.e_kin, r.e_pot];
        for (i, v) in values.iter().enumerate() {
            CdrWriter::new(&mut self.buf).u64(r.tick).f64(r.t).f64(*v);
            self.put_buf(self.ch.scalars[i + 1], seq, at)?;
        }
        CdrWriter::new(&mut self.buf)
            .u64(r.tick)
            .f64(r.t)
            .i64(r.wake_latency_ns)
            .i64(r.compute_ns)
            .u64(r.skipped_before)
            .bool(r.deadline_missed)
            .bool(r.safe_mode);
        self.put_buf(self.ch.timing_loop, seq, at)?;
        self.loop_seq = self.loop_seq.wrapping_add(1);
        self.maybe_flush()
    }

    /// Write one sequence tick's timing.
    pub fn write_sequence(&mut self, r: &SequenceRecord) -> Result<()> {
        let seq = self.seq_seq;
        CdrWriter::new(&mut self.buf)
            .u64(r.tick)
            .f64(r.release_ns as f64 * 1e-9)
            .i64(r.wake_latency_ns)
            .i64(r.compute_ns)
            .u64(r.skipped_before)
            .bool(r.deadline_missed)
            .bool(false);
        self.put_buf(self.ch.timing_seq, seq, r.release_ns)?;
        self.seq_seq = self.seq_seq.wrapping_add(1);
        self.maybe_flush()
    }

    /// Write one event.
    pub fn write_event(&mut self, e: &EventRecord) -> Result<()> {
        let seq = self.event_seq;
        let v = serde_json::json!({
            "tick": e.tick,
            "t": e.t_ns as f64 * 1e-9,
            "layer": e.layer.name(),
            "kind": e.kind.name(),
            "value": if e.value.is_finite() { e.value } else { 0.0 },
        });
        let data = serde_json::to_vec(&v).expect("json");
        self.put(self.ch.events, seq, e.t_ns, &data)?;
        self.event_seq = self.event_seq.wrapping_add(1);
        self.maybe_flush()
    }

    /// Write `/easc/stats` and the `easc.run_end` metadata record (how the run ended: e.g.
    /// `interrupted` = `SIGINT`), finish the file (summary, footer) and flush it. Returns
    /// messages written.
    pub fn finish(
        mut self,
        stats: &serde_json::Value,
        end_rel_ns: u64,
        run_end: &[(&str, String)],
    ) -> Result<u64> {
        let data = serde_json::to_vec(stats).expect("json");
        self.put(self.ch.stats, 0, end_rel_ns, &data)?;
        self.flush_chunk()?;
        let md = mcap::records::Metadata {
            name: "easc.run_end".into(),
            metadata: run_end
                .iter()
                .map(|(k, v)| (k.to_string(), v.clone()))
                .collect(),
        };
        if let Err(e) = self.w.write_metadata(&md) {
            return Err(self.write_error("write recording", &e));
        }
        if let Err(e) = self.w.finish() {
            return Err(self.write_error("finish recording", &e));
        }
        let Self { w, path, .. } = self;
        w.into_inner()
            .into_inner()
            .map_err(|e| RuntimeError::io("finish recording", &path, e.error()))?;
        Ok(self.written)
    }
}
