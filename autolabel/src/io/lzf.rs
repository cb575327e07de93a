//! LZF (liblzf, Marc Lehmann), the compression of PCD `DATA binary_compressed`.
//!
//! The stream is a sequence of chunks, each starting with a control byte `c`:
//! - `c < 32`: a literal run; the next `c + 1` bytes are copied to the output;
//! - otherwise a back reference of length `(c >> 5) + 2` (when `c >> 5 == 7` the next byte is
//!   added to the length), starting `((c & 0x1f) << 8) + next_byte + 1` bytes back in the output.
//!
//! [`decompress`] checks every bound, so corrupt input is an error, never a panic.
//! [`compress`] is a small greedy compressor (hash of 3 bytes, as liblzf), used to write
//! `binary_compressed` PCD files and to test the decompressor on back references.

/// Why LZF data could not be decompressed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LzfError {
    /// A literal run or back reference goes past the end of the compressed input.
    #[error("compressed data ends inside a chunk at byte {0}")]
    InputEnds(usize),
    /// The output would grow past the expected size.
    #[error("decompressed data exceeds the expected {0} bytes")]
    OutputOverflow(usize),
    /// A back reference points before the start of the output.
    #[error(
        "back reference at input byte {at} points {back} bytes back with only {have} bytes written"
    )]
    BadReference {
        /// Input offset of the control byte.
        at: usize,
        /// Distance back.
        back: usize,
        /// Output written so far.
        have: usize,
    },
    /// The data decompressed to fewer bytes than expected.
    #[error("decompressed to {got} bytes, expected {expected}")]
    ShortOutput {
        /// Bytes produced.
        got: usize,
        /// Bytes expected.
        expected: usize,
    },
}

/// Decompress `input`, which must expand to exactly `expected` bytes.
pub fn decompress(input: &[u8], expected: usize) -> Result<Vec<u8>, LzfError> {
    // Never pre-allocate more than the input could possibly expand to (about 132x at most).
    let mut out: Vec<u8> = Vec::with_capacity(expected.min(input.len().saturating_mul(133)));
    let mut ip = 0usize;
    while ip < input.len() {
        let at = ip;
        let ctrl = input[ip] as usize;
        ip += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            let end = ip
                .checked_add(len)
                .filter(|&e| e <= input.len())
                .ok_or(LzfError::InputEnds(at))?;
            if out.len() + len > expected {
                return Err(LzfError::OutputOverflow(expected));
            }
            out.extend_from_slice(&input[ip..end]);
            ip = end;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                len += *input.get(ip).ok_or(LzfError::InputEnds(at))? as usize;
                ip += 1;
            }
            let low = *input.get(ip).ok_or(LzfError::InputEnds(at))? as usize;
            ip += 1;
            len += 2;
            let back = ((ctrl & 0x1f) << 8) + low + 1;
            if back > out.len() {
                return Err(LzfError::BadReference {
                    at,
                    back,
                    have: out.len(),
                });
            }
            if out.len() + len > expected {
                return Err(LzfError::OutputOverflow(expected));
            }
            let start = out.len() - back;
            // Byte by byte: the reference may overlap the bytes being written.
            for k in 0..len {
                let b = out[start + k];
                out.push(b);
            }
        }
    }
    if out.len() != expected {
        return Err(LzfError::ShortOutput {
            got: out.len(),
            expected,
        });
    }
    Ok(out)
}

/// Compress `input` into an LZF stream that [`decompress`] (and liblzf's `lzf_decompress`)
/// restores exactly.
pub fn compress(input: &[u8]) -> Vec<u8> {
    const HLOG: usize = 14;
    const MAX_OFF: usize = 1 << 13; // 8192
    const MAX_REF: usize = (1 << 8) + (1 << 3); // 264
    let mut table = vec![usize::MAX; 1 << HLOG];
    let mut out = Vec::with_capacity(input.len() + input.len() / 16 + 8);
    let mut lit: Vec<u8> = Vec::with_capacity(32);
    let flush = |lit: &mut Vec<u8>, out: &mut Vec<u8>| {
        if !lit.is_empty() {
            out.push((lit.len() - 1) as u8);
            out.extend_from_slice(lit);
            lit.clear();
        }
    };
    let mut ip = 0usize;
    while ip < input.len() {
        if ip + 2 < input.len() {
            let h = ((input[ip] as usize) << 16
                | (input[ip + 1] as usize) << 8
                | input[ip + 2] as usize)
                .wrapping_mul(2654435761)
                >> 8
                & ((1 << HLOG) - 1);
            let cand = table[h];
            table[h] = ip;
            if cand != usize::MAX
                && ip - cand <= MAX_OFF
                && input[cand..cand + 3] == input[ip..ip + 3]
            {
                let max_len = (input.len() - ip).min(MAX_REF);
                let mut len = 3;
                while len < max_len && input[cand + len] == input[ip + len] {
                    len += 1;
                }
                flush(&mut lit, &mut out);
                let off = ip - cand - 1;
                let l = len - 2;
                if l < 7 {
                    out.push(((l << 5) | (off >> 8)) as u8);
                } else {
                    out.push(((7 << 5) | (off >> 8)) as u8);
                    out.push((l - 7) as u8);
                }
                out.push((off & 0xff) as u8);
                ip += len;
                continue;
            }
        }
        lit.push(input[ip]);
        if lit.len() == 32 {
            flush(&mut lit, &mut out);
        }
        ip += 1;
    }
    flush(&mut lit, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-derived stream: literal "abc" (ctrl 2), then a back reference of length 5
    /// (ctrl = (5-2)<<5 | 0 = 0x60, low byte 2 → distance 3), which overlaps itself:
    /// "abc" + "abcab" = "abcabcab".
    #[test]
    fn decompress_hand_stream_with_overlapping_reference() {
        let s = [0x02, b'a', b'b', b'c', 0x60, 0x02];
        assert_eq!(decompress(&s, 8).unwrap(), b"abcabcab");
        // Long reference: ctrl 0xE0 (len field 7) + extra byte 3 → 7+3+2 = 12 bytes at distance 1.
        let s = [0x00, b'z', 0xE0, 0x03, 0x00];
        assert_eq!(decompress(&s, 13).unwrap(), vec![b'z'; 13]);
    }

    #[test]
    fn decompress_rejects_corruption() {
        assert_eq!(decompress(&[0x05, 1, 2], 6), Err(LzfError::InputEnds(0)));
        assert!(matches!(
            decompress(&[0x60, 0x00], 8),
            Err(LzfError::BadReference { .. })
        ));
        assert_eq!(
            decompress(&[0x01, 1, 2], 1),
            Err(LzfError::OutputOverflow(1))
        );
        assert_eq!(
            decompress(&[0x01, 1, 2], 3),
            Err(LzfError::ShortOutput {
                got: 2,
                expected: 3
            })
        );
        assert_eq!(
            decompress(&[0x00, 1, 0xE0], 100),
            Err(LzfError::InputEnds(2))
        );
    }

    #[test]
    fn compress_roundtrips_and_compresses_repetitive_data() {
        let mut data = Vec::new();
        for i in 0..5000u32 {
            data.extend_from_slice(&(i % 37).to_le_bytes());
            data.extend_from_slice(&[0u8; 9]);
        }
        let c = compress(&data);
        assert!(c.len() < data.len() / 3, "{} vs {}", c.len(), data.len());
        assert_eq!(decompress(&c, data.len()).unwrap(), data);
        for data in [&b""[..], b"a", b"ab", b"abc", b"aaaa"] {
            assert_eq!(decompress(&compress(data), data.len()).unwrap(), data);
        }
    }
}
