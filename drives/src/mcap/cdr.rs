//! Plain CDR (XCDR1, little endian), the encoding ROS 2 writes into MCAP bags: a 4-byte
//! encapsulation header (`00 01 00 00`), then the fields, each primitive aligned to its own
//! size from the end of the header; strings as a uint32 length counting a closing NUL, then
//! the bytes and the NUL; sequences as a uint32 count, then the elements.

/// Encapsulation header of little-endian plain CDR.
pub const CDR_LE: [u8; 4] = [0, 1, 0, 0];

/// Reads CDR fields in order.
pub struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

/// What is wrong with a message: the field being read and why.
#[derive(Debug, Clone, PartialEq)]
pub struct CdrError(pub String);

impl std::fmt::Display for CdrError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

type R<T> = Result<T, CdrError>;

impl<'a> Reader<'a> {
    /// A reader after the encapsulation header, which must say little-endian CDR.
    pub fn new(msg: &'a [u8]) -> R<Self> {
        match msg.get(..2) {
            Some([0, 1]) => Ok(Reader {
                buf: &msg[4.min(msg.len())..],
                pos: 0,
            }),
            Some([0, 0]) => Err(CdrError("big-endian CDR is not supported".into())),
            Some(h) => Err(CdrError(format!("encapsulation {h:02x?} is not plain CDR"))),
            None => Err(CdrError("message shorter than its CDR header".into())),
        }
    }

    fn align(&mut self, n: usize) {
        self.pos = self.pos.div_ceil(n) * n;
    }

    /// `n` raw bytes.
    pub fn bytes(&mut self, n: usize, what: &str) -> R<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.buf.len());
        match end {
            Some(e) => {
                let s = &self.buf[self.pos..e];
                self.pos = e;
                Ok(s)
            }
            None => Err(CdrError(format!(
                "{what}: {n} bytes at offset {} past the end of the message ({} bytes)",
                self.pos + 4,
                self.buf.len() + 4
            ))),
        }
    }

    fn fixed<const N: usize>(&mut self, what: &str) -> R<[u8; N]> {
        self.align(N);
        let b = self.bytes(N, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(b);
        Ok(a)
    }

    /// A uint8 (or bool).
    pub fn u8(&mut self, what: &str) -> R<u8> {
        Ok(self.fixed::<1>(what)?[0])
    }
    /// A uint32.
    pub fn u32(&mut self, what: &str) -> R<u32> {
        Ok(u32::from_le_bytes(self.fixed(what)?))
    }
    /// An int32.
    pub fn i32(&mut self, what: &str) -> R<i32> {
        Ok(i32::from_le_bytes(self.fixed(what)?))
    }
    /// A float64.
    pub fn f64(&mut self, what: &str) -> R<f64> {
        Ok(f64::from_le_bytes(self.fixed(what)?))
    }
    /// A string.
    pub fn string(&mut self, what: &str) -> R<String> {
        let n = self.u32(what)? as usize;
        let b = self.bytes(n, what)?;
        let b = b.strip_suffix(&[0]).unwrap_or(b);
        String::from_utf8(b.to_vec()).map_err(|_| CdrError(format!("{what}: not UTF-8")))
    }
    /// A sequence<uint8>.
    pub fn byte_seq(&mut self, what: &str) -> R<&'a [u8]> {
        let n = self.u32(what)? as usize;
        self.bytes(n, what)
    }
    /// `n` float64 values.
    pub fn f64s(&mut self, n: usize, what: &str) -> R<Vec<f64>> {
        (0..n).map(|_| self.f64(what)).collect()
    }
}

/// Writes CDR fields in order (the tests' and tools' side of [`Reader`]).
pub struct Writer {
    buf: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Self {
        Writer {
            buf: CDR_LE.to_vec(),
        }
    }
}

impl Writer {
    fn align(&mut self, n: usize) {
        let body = self.buf.len() - 4;
        let pad = body.div_ceil(n) * n - body;
        self.buf.extend(std::iter::repeat_n(0, pad));
    }
    /// A uint8 (or bool).
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }
    /// A uint32.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.align(4);
        self.buf.extend(v.to_le_bytes());
        self
    }
    /// An int32.
    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.align(4);
        self.buf.extend(v.to_le_bytes());
        self
    }
    /// A float64.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.buf.extend(v.to_le_bytes());
        self
    }
    /// A string.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.u32(s.len() as u32 + 1);
        self.buf.extend(s.as_bytes());
        self.buf.push(0);
        self
    }
    /// A sequence<uint8>.
    pub fn byte_seq(&mut self, b: &[u8]) -> &mut Self {
        self.u32(b.len() as u32);
        self.buf.extend(b);
        self
    }
    /// The message bytes.
    pub fn finish(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_after_the_header() {
        // A uint8 then a float64: 7 bytes of padding after the byte (offset 1 -> 8).
        let m = Writer::default().u8(7).f64(1.5).finish();
        assert_eq!(m.len(), 4 + 8 + 8);
        let mut r = Reader::new(&m).unwrap();
        assert_eq!(r.u8("a").unwrap(), 7);
        assert_eq!(r.f64("b").unwrap(), 1.5);
        assert!(r.u8("c").is_err());
    }

    #[test]
    fn strings_count_their_nul() {
        let m = Writer::default().string("ab").finish();
        assert_eq!(&m[4..], &[3, 0, 0, 0, b'a', b'b', 0]);
        assert_eq!(Reader::new(&m).unwrap().string("s").unwrap(), "ab");
    }
}
