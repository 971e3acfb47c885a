//! Every length an MCAP file announces, checked against the bytes that hold it
//! before the `mcap` crate reads the file.
//!
//! The crate reserves a string's or a map's announced length before it reads it
//! (a fuzzing find: a 156-byte file whose footer points its summary into junk made
//! it reserve 2.8 GB). This walk reads every record's framing and the length
//! fields inside the records that have them (MCAP spec, "Records"), and refuses a
//! file in which any of them is longer than what contains it.

/// Largest uncompressed size a compressed chunk may announce, bytes: far above a
/// chunk of any recording (the teacher writes uncompressed chunks of a few MB).
pub const MAX_UNCOMPRESSED_CHUNK: u64 = 1 << 30;

const MAGIC_LEN: usize = 8;

/// A reader of one record body that checks each length against what is left.
struct Body<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Body<'a> {
    fn left(&self) -> usize {
        self.b.len() - self.at
    }

    fn skip(&mut self, n: usize) -> Result<(), String> {
        if n > self.left() {
            return Err(format!("{n} bytes announced, {} left", self.left()));
        }
        self.at += n;
        Ok(())
    }

    fn u32(&mut self) -> Result<u32, String> {
        let s = self.b.get(self.at..self.at + 4).ok_or("truncated")?;
        self.at += 4;
        Ok(u32::from_le_bytes(s.try_into().map_err(|_| "truncated")?))
    }

    fn u64(&mut self) -> Result<u64, String> {
        let s = self.b.get(self.at..self.at + 8).ok_or("truncated")?;
        self.at += 8;
        Ok(u64::from_le_bytes(s.try_into().map_err(|_| "truncated")?))
    }

    /// A u32-prefixed string or byte array.
    fn prefixed32(&mut self) -> Result<&'a [u8], String> {
        let n = self.u32()? as usize;
        let start = self.at;
        self.skip(n)?;
        Ok(&self.b[start..start + n])
    }

    /// A u64-prefixed byte array.
    fn prefixed64(&mut self) -> Result<&'a [u8], String> {
        let n = usize::try_from(self.u64()?).map_err(|_| "a length beyond memory")?;
        let start = self.at;
        self.skip(n)?;
        Ok(&self.b[start..start + n])
    }

    /// A map of strings to strings: its byte length, then each key and value.
    fn string_map(&mut self) -> Result<(), String> {
        let mut m = Body {
            b: self.prefixed32()?,
            at: 0,
        };
        while m.left() > 0 {
            m.prefixed32()?;
            m.prefixed32()?;
        }
        Ok(())
    }
}

/// Checks the records of `bytes` (a whole MCAP file, or a chunk's records).
fn records(bytes: &[u8], base: usize) -> Result<(), String> {
    let mut at = 0;
    while at < bytes.len() {
        let here = base + at;
        let Some(head) = bytes.get(at..at + 9) else {
            return Err(format!("a record at offset {here} is cut short"));
        };
        let op = head[0];
        let len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
        let left = (bytes.len() - at - 9) as u64;
        if len > left {
            return Err(format!(
                "the record at offset {here} (opcode 0x{op:02x}) announces {len} bytes, {left} follow"
            ));
        }
        let body = &bytes[at + 9..at + 9 + len as usize];
        record(op, body, here + 9)
            .map_err(|e| format!("the record at offset {here} (opcode 0x{op:02x}): {e}"))?;
        at += 9 + len as usize;
    }
    Ok(())
}

/// Checks the length fields inside one record's body.
fn record(op: u8, body: &[u8], offset: usize) -> Result<(), String> {
    let mut r = Body { b: body, at: 0 };
    match op {
        // Header: profile, library.
        0x01 => {
            r.prefixed32()?;
            r.prefixed32()?;
        }
        // Schema: id, name, encoding, data.
        0x03 => {
            r.skip(2)?;
            r.prefixed32()?;
            r.prefixed32()?;
            r.prefixed32()?;
        }
        // Channel: id, schema id, topic, message encoding, metadata.
        0x04 => {
            r.skip(4)?;
            r.prefixed32()?;
            r.prefixed32()?;
            r.string_map()?;
        }
        // Chunk: start, end, uncompressed size and crc, compression, records.
        0x06 => {
            r.skip(16)?;
            let uncompressed = r.u64()?;
            r.skip(4)?;
            let compression = r.prefixed32()?;
            let start = r.at + 8;
            let inner = r.prefixed64()?;
            if compression.is_empty() {
                records(inner, offset + start)?;
            } else if uncompressed > MAX_UNCOMPRESSED_CHUNK {
                return Err(format!(
                    "a compressed chunk announces {uncompressed} bytes uncompressed (at most {MAX_UNCOMPRESSED_CHUNK})"
                ));
            }
        }
        // Message index: channel, then (time, offset) pairs.
        0x07 => {
            r.skip(2)?;
            r.prefixed32()?;
        }
        // Chunk index: four u64, message index offsets, length, compression, sizes.
        0x08 => {
            r.skip(32)?;
            r.prefixed32()?;
            r.skip(8)?;
            r.prefixed32()?;
        }
        // Attachment: times, name, media type, data.
        0x09 => {
            r.skip(16)?;
            r.prefixed32()?;
            r.prefixed32()?;
            r.prefixed64()?;
        }
        // Attachment index: five u64, name, media type.
        0x0A => {
            r.skip(40)?;
            r.prefixed32()?;
            r.prefixed32()?;
        }
        // Statistics: counts and times, then channel message counts.
        0x0B => {
            r.skip(8 + 2 + 4 * 4 + 16)?;
            r.prefixed32()?;
        }
        // Metadata: name, map.
        0x0C => {
            r.prefixed32()?;
            r.string_map()?;
        }
        // Metadata index: offset, length, name.
        0x0D => {
            r.skip(16)?;
            r.prefixed32()?;
        }
        // Footer, message, summary offset, data end, and what a later version
        // adds: no lengths inside, or none this reader needs.
        _ => {}
    }
    Ok(())
}

/// Checks every length `bytes` announces (a whole MCAP file: magic, records,
/// magic); `Err` says which record and what it announced.
pub fn check(bytes: &[u8]) -> Result<(), String> {
    if bytes.len() < 2 * MAGIC_LEN {
        return Err(format!("{} bytes: too short for an MCAP file", bytes.len()));
    }
    records(&bytes[MAGIC_LEN..bytes.len() - MAGIC_LEN], MAGIC_LEN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fuzzers_file_is_refused_before_the_crate_reads_it() {
        let bad = include_bytes!("../../../fuzz/regressions/teaching_mcap-oom.mcap");
        let e = check(bad).expect_err("refused");
        assert!(e.contains("announces"), "{e}");
    }

    #[test]
    fn a_string_longer_than_its_record_is_refused() {
        // Magic, a header record whose profile announces 0xaa000000 bytes, magic.
        let mut f = b"\x89MCAP0\r\n".to_vec();
        f.push(0x01);
        f.extend_from_slice(&8u64.to_le_bytes());
        f.extend_from_slice(&0xaa00_0000u32.to_le_bytes());
        f.extend_from_slice(&0u32.to_le_bytes());
        f.extend_from_slice(b"\x89MCAP0\r\n");
        let e = check(&f).expect_err("refused");
        assert!(
            e.contains("opcode 0x01") && e.contains("2852126720 bytes announced"),
            "{e}"
        );
    }
}
