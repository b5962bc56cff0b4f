//! CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, init and xor-out 0xFFFFFFFF), the
//! checksum of zlib and Ethernet, by the `crc32fast` crate (table-driven or SIMD, as the CPU
//! allows; the same crate MCAP files are checked with).

/// CRC-32 of `bytes`.
#[inline]
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

#[cfg(test)]
mod tests {
    use super::crc32;

    #[test]
    fn check_value() {
        // The standard check value of CRC-32/ISO-HDLC, and zlib's crc32 of a frame-like buffer
        // (`python3 -c "import zlib; print(hex(zlib.crc32(bytes(range(256)) * 3)))"`).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        let buf: Vec<u8> = (0..768).map(|i| (i % 256) as u8).collect();
        assert_eq!(crc32(&buf), ZLIB_RANGE_X3);
    }

    const ZLIB_RANGE_X3: u32 = 0xB0C0_DF2A;
}
