//! CRC-32 (IEEE 802.3, the one of zlib, PNG and Ethernet): reflected
//! polynomial `0xEDB88320`, initial value and final xor `0xFFFF_FFFF`.
//!
//! The 256-entry table is computed at compile time by a `const fn`; the
//! checksum itself is a byte-wise table loop: no allocation, no panic.

/// The reflected IEEE polynomial.
const POLY: u32 = 0xEDB8_8320;

/// Lookup table: the CRC of each single byte value, computed at compile time.
const TABLE: [u32; 256] = make_table();

/// Builds the byte-wise lookup table for [`POLY`].
const fn make_table() -> [u32; 256] {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut bit = 0;
        while bit < 8 {
            c = if c & 1 != 0 { POLY ^ (c >> 1) } else { c >> 1 };
            bit += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
}

/// CRC-32 (IEEE) of `bytes`.
pub const fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    let mut i = 0;
    while i < bytes.len() {
        crc = TABLE[((crc ^ bytes[i] as u32) & 0xFF) as usize] ^ (crc >> 8);
        i += 1;
    }
    !crc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_check_value() {
        // The catalogued check value of CRC-32/ISO-HDLC.
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn known_vectors() {
        // Values from zlib.crc32.
        assert_eq!(crc32(b""), 0);
        assert_eq!(
            crc32(b"The quick brown fox jumps over the lazy dog"),
            0x414F_A339
        );
    }

    #[test]
    fn table_entries() {
        assert_eq!(TABLE[0], 0);
        assert_eq!(TABLE[1], 0x7707_3096);
        assert_eq!(TABLE[255], 0x2D02_EF8D);
    }

    #[test]
    fn usable_in_const_context() {
        const C: u32 = crc32(b"TLOP");
        assert_eq!(C, crc32(b"TLOP"));
        assert_ne!(C, crc32(b"TLOQ"));
    }
}
