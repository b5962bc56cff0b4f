//! A minimal little-endian CDR (XCDR1, the ROS 2 `cdr` message encoding) writer and reader for
//! the fixed-layout messages of [`super::topics`]. Alignment is relative to the end of the
//! 4-byte encapsulation header, as the CDR standard requires.

/// Encapsulation header: plain CDR, little endian.
pub const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Serialises into a reused buffer (no allocation once the buffer has grown).
pub struct CdrWriter<'a> {
    buf: &'a mut Vec<u8>,
}

impl<'a> CdrWriter<'a> {
    /// Start a message (clears `buf`, writes the header).
    pub fn new(buf: &'a mut Vec<u8>) -> Self {
        buf.clear();
        buf.extend_from_slice(&HEADER);
        Self { buf }
    }
    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }
    /// `uint64`.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// `int64`.
    pub fn i64(&mut self, v: i64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// `float64`.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
        self
    }
    /// `float64[N]` (fixed array: no length prefix).
    pub fn f64s(&mut self, v: &[f64]) -> &mut Self {
        for x in v {
            self.f64(*x);
        }
        self
    }
    /// `bool`.
    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.buf.push(v as u8);
        self
    }
}

/// Reads what [`CdrWriter`] wrote; every read checks bounds.
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
}

/// A decoding failure: what was expected at which byte offset.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CdrError(pub String);

impl<'a> CdrReader<'a> {
    /// Check the header and start reading.
    pub fn new(data: &'a [u8]) -> Result<Self, CdrError> {
        if data.len() < 4 || data[..4] != HEADER {
            return Err(CdrError(format!(
                "expected CDR little-endian header {:02x?}, found {:02x?}",
                HEADER,
                &data[..data.len().min(4)]
            )));
        }
        Ok(Self { data, pos: 4 })
    }
    fn align(&mut self, n: usize) {
        while (self.pos - 4) % n != 0 {
            self.pos += 1;
        }
    }
    fn take8(&mut self, what: &str) -> Result<[u8; 8], CdrError> {
        self.align(8);
        let end = self.pos + 8;
        let b = self.data.get(self.pos..end).ok_or_else(|| {
            CdrError(format!(
                "truncated: field `{what}` needs bytes {}..{end}, message has {}",
                self.pos,
                self.data.len()
            ))
        })?;
        self.pos = end;
        Ok(b.try_into().expect("8 bytes"))
    }
    /// `uint64`.
    pub fn u64(&mut self, what: &str) -> Result<u64, CdrError> {
        Ok(u64::from_le_bytes(self.take8(what)?))
    }
    /// `int64`.
    pub fn i64(&mut self, what: &str) -> Result<i64, CdrError> {
        Ok(i64::from_le_bytes(self.take8(what)?))
    }
    /// `float64`.
    pub fn f64(&mut self, what: &str) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.take8(what)?))
    }
    /// `float64[n]`.
    pub fn f64s(&mut self, n: usize, what: &str) -> Result<Vec<f64>, CdrError> {
        (0..n).map(|_| self.f64(what)).collect()
    }
    /// `bool`.
    pub fn bool(&mut self, what: &str) -> Result<bool, CdrError> {
        let b = *self.data.get(self.pos).ok_or_else(|| {
            CdrError(format!(
                "truncated: field `{what}` at byte {}, message has {}",
                self.pos,
                self.data.len()
            ))
        })?;
        self.pos += 1;
        match b {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(CdrError(format!(
                "field `{what}`: expected bool 0 or 1, found {v}"
            ))),
        }
    }
    /// Fail if bytes are left over (a message of another layout).
    pub fn finish(&self, what: &str) -> Result<(), CdrError> {
        if self.pos == self.data.len() {
            Ok(())
        } else {
            Err(CdrError(format!(
                "{what}: {} trailing bytes (message longer than its schema)",
                self.data.len() - self.pos
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_with_alignment() {
        let mut buf = Vec::new();
        let mut w = CdrWriter::new(&mut buf);
        w.u64(7)
            .f64(-0.5)
            .f64s(&[1.0, 2.0])
            .bool(true)
            .bool(false)
            .i64(-3);
        // header 4 + 8 + 8 + 16 + 2 bools, then int64 aligned to 8 (6 padding bytes) + 8
        assert_eq!(buf.len(), 4 + 8 + 8 + 16 + 2 + 6 + 8);
        let mut r = CdrReader::new(&buf).unwrap();
        assert_eq!(r.u64("a").unwrap(), 7);
        assert_eq!(r.f64("b").unwrap(), -0.5);
        assert_eq!(r.f64s(2, "c").unwrap(), vec![1.0, 2.0]);
        assert!(r.bool("d").unwrap());
        assert!(!r.bool("e").unwrap());
        assert_eq!(r.i64("f").unwrap(), -3);
        r.finish("m").unwrap();
        // truncated and malformed inputs are named
        assert!(CdrReader::new(&buf[..10]).unwrap().u64("x").is_err());
        let mut short = CdrReader::new(&buf[..12]).unwrap();
        short.u64("tick").unwrap();
        assert!(short.f64("t").unwrap_err().0.contains("`t`"));
        assert!(CdrReader::new(&[1, 2, 3]).is_err());
    }
}
