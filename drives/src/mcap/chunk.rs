//! Messages read out of an MCAP chunk without decompressing more of it than they need.
//!
//! The `mcap` crate's `stream_chunk` and `seek_message` decode every record of a chunk up to
//! the one asked for, copying each; a point cloud of a zstd bag cost about two
//! decompressions and several copies of its chunk (one when the bag was indexed, one when
//! the scan was read). Here a [`Cursor`] streams one chunk's records once, in offset order:
//! it skips to a message's offset (an uncompressed chunk is only sliced), reads its 9-byte
//! record header and as many bytes of its payload as asked (all of it, or a prefix holding
//! the ROS header), and goes on from there. Supported compressions: none, `zstd`, `lz4`
//! (the three of the MCAP specification).
//!
//! What is checked: the record at an index offset is a message of the indexed channel, and
//! it lies inside the chunk's stated uncompressed size. The chunk's CRC is not (it would need
//! the whole chunk decompressed); the zstd and lz4 frames' own checks and the CDR parsers
//! catch corrupt bytes.

use std::io::Read;

use ::mcap::records::{op, ChunkIndex, Record};

/// Bytes of a message record before its payload: channel id (2), sequence (4), log and
/// publish times (8 each).
const MESSAGE_FIELDS: u64 = 22;

/// A forward-only reader of one chunk's uncompressed records.
pub(super) struct Cursor<'a> {
    inner: Inner<'a>,
    /// Uncompressed bytes consumed so far.
    pos: u64,
    /// The chunk's uncompressed size, as its header states.
    size: u64,
    /// The chunk's compressed bytes.
    compressed: usize,
}

enum Inner<'a> {
    Plain(&'a [u8]),
    Stream(Box<dyn Read + 'a>),
}

/// One message read by a [`Cursor`]: its channel and (part of) its payload.
pub(super) struct Message {
    /// The channel id of the record.
    pub channel: u16,
    /// The payload's length in the record.
    pub len: u64,
    /// The payload's first bytes (all of them when asked for all).
    pub data: Vec<u8>,
}

/// The chunk record of `index` in the mapped file: its header and its (compressed) records.
fn chunk_record<'a>(
    map: &'a [u8],
    index: &ChunkIndex,
) -> Result<(::mcap::records::ChunkHeader, &'a [u8]), String> {
    let start = index.chunk_start_offset as usize;
    let end = start
        .checked_add(index.chunk_length as usize)
        .filter(|&e| e <= map.len() && start + 9 <= e)
        .ok_or("a chunk index points outside the file")?;
    if map[start] != op::CHUNK {
        return Err(format!("no chunk at offset {start}"));
    }
    let (header, data) = match ::mcap::parse_record(op::CHUNK, &map[start + 9..end]) {
        Ok(Record::Chunk { header, data }) => (header, data),
        Ok(_) => return Err(format!("no chunk at offset {start}")),
        Err(e) => return Err(format!("the chunk at offset {start}: {e}")),
    };
    // Records of a chunk parsed from the mapped file borrow from it.
    match data {
        std::borrow::Cow::Borrowed(b) => Ok((header, b)),
        std::borrow::Cow::Owned(_) => Err("a chunk that is not in the file".into()),
    }
}

thread_local! {
    /// Each thread's zstd decompression context, kept between chunks.
    static ZSTD: std::cell::RefCell<Option<zstd::bulk::Decompressor<'static>>> =
        const { std::cell::RefCell::new(None) };
}

/// Largest chunk decompressed whole, bytes: a header stating more is refused before any
/// memory is asked for.
const MAX_WHOLE: u64 = 1 << 30;

/// Bytes a chunk of `compressed` bytes is taken to hold at most before its bytes arrive:
/// memory asked for up front (a chunk whose header states more is read as a stream, its
/// buffers growing with what it really holds).
fn plausible(compressed: usize) -> u64 {
    16 * compressed as u64 + (1 << 20)
}

/// The message record at uncompressed `offset` of the chunk `index`, read by decompressing
/// the whole chunk in one call: for a message that fills most of its chunk (a point cloud),
/// where it saves the streaming decoder's window copies. Chunks that are not zstd go through
/// a [`Cursor`].
pub(super) fn whole(map: &[u8], index: &ChunkIndex, offset: u64) -> Result<Message, String> {
    let (header, data) = chunk_record(map, index)?;
    if header.compression != "zstd" {
        return Cursor::open(map, index)?.message(offset, u64::MAX);
    }
    let size = header.uncompressed_size;
    if size > MAX_WHOLE {
        return Err(format!("a chunk of {size} bytes uncompressed"));
    }
    if size > plausible(data.len()) {
        return Cursor::open(map, index)?.message(offset, u64::MAX);
    }
    let mut buf = Vec::with_capacity(size as usize);
    ZSTD.with(|z| -> Result<(), String> {
        let mut z = z.borrow_mut();
        if z.is_none() {
            *z = Some(zstd::bulk::Decompressor::new().map_err(|e| format!("zstd: {e}"))?);
        }
        let d = z.as_mut().expect("set above");
        d.decompress_to_buffer(data, &mut buf)
            .map_err(|e| format!("decompressing a zstd chunk: {e}"))?;
        Ok(())
    })?;
    if buf.len() as u64 != size {
        return Err(format!(
            "a chunk of {} bytes uncompressed where its header says {size}",
            buf.len()
        ));
    }
    let m = Cursor {
        inner: Inner::Plain(&buf),
        pos: 0,
        size,
        compressed: buf.len(),
    }
    .message(offset, 0)?;
    let start = (offset + 9 + MESSAGE_FIELDS) as usize;
    buf.truncate(start + m.len as usize);
    buf.drain(..start);
    Ok(Message { data: buf, ..m })
}

impl<'a> Cursor<'a> {
    /// A cursor at the start of the records of the chunk `index` of the mapped file `map`.
    pub fn open(map: &'a [u8], index: &ChunkIndex) -> Result<Self, String> {
        let start = index.chunk_start_offset as usize;
        let (header, data) = chunk_record(map, index)?;
        let inner = match header.compression.as_str() {
            "" => Inner::Plain(data),
            "zstd" => Inner::Stream(Box::new(
                zstd::stream::read::Decoder::with_buffer(data)
                    .map_err(|e| format!("the zstd chunk at offset {start}: {e}"))?,
            )),
            "lz4" => Inner::Stream(Box::new(
                lz4::Decoder::new(data)
                    .map_err(|e| format!("the lz4 chunk at offset {start}: {e}"))?,
            )),
            other => return Err(format!("chunk compression `{other}` is not supported")),
        };
        Ok(Cursor {
            inner,
            pos: 0,
            size: header.uncompressed_size,
            compressed: data.len(),
        })
    }

    /// The message record at uncompressed `offset` (not before the cursor) with its payload's
    /// first `max_len` bytes (`u64::MAX`: all of it).
    pub fn message(&mut self, offset: u64, max_len: u64) -> Result<Message, String> {
        if offset < self.pos {
            return Err(format!("message offsets out of order at {offset}"));
        }
        if offset.saturating_add(9) > self.size {
            return Err(format!(
                "a message offset {offset} at or past the chunk's end ({} bytes)",
                self.size
            ));
        }
        self.skip(offset - self.pos)?;
        let head = self.read(9)?;
        let record_len = u64::from_le_bytes(head[1..9].try_into().expect("8 bytes"));
        if head[0] != op::MESSAGE || record_len < MESSAGE_FIELDS {
            return Err(format!("no message record at chunk offset {offset}"));
        }
        if offset.saturating_add(9).saturating_add(record_len) > self.size {
            return Err(format!(
                "the message at chunk offset {offset} ({record_len} bytes) ends past the chunk ({} bytes)",
                self.size
            ));
        }
        let fields = self.read(MESSAGE_FIELDS)?;
        let len = record_len - MESSAGE_FIELDS;
        Ok(Message {
            channel: u16::from_le_bytes([fields[0], fields[1]]),
            len,
            data: self.read(len.min(max_len))?,
        })
    }

    fn skip(&mut self, n: u64) -> Result<(), String> {
        match &mut self.inner {
            Inner::Plain(b) => {
                let k = usize::try_from(n).ok().filter(|&k| k <= b.len());
                *b = &b[k.ok_or("a message offset past the chunk's records")?..];
            }
            Inner::Stream(r) => {
                let got = std::io::copy(&mut r.take(n), &mut std::io::sink())
                    .map_err(|e| format!("decompressing a chunk: {e}"))?;
                if got != n {
                    return Err("a message offset past the chunk's records".into());
                }
            }
        }
        self.pos += n;
        Ok(())
    }

    /// The next `n` bytes (fewer in the file is an error; the buffer grows with what arrives,
    /// so a lying length cannot ask for memory the chunk does not hold).
    fn read(&mut self, n: u64) -> Result<Vec<u8>, String> {
        let short = || format!("a chunk's records end before {n} more bytes");
        let v = match &mut self.inner {
            Inner::Plain(b) => {
                let k = usize::try_from(n)
                    .ok()
                    .filter(|&k| k <= b.len())
                    .ok_or_else(short)?;
                let (head, rest) = b.split_at(k);
                *b = rest;
                head.to_vec()
            }
            Inner::Stream(r) => {
                // Up front only what the chunk can plausibly hold: the rest grows as the
                // bytes arrive.
                let cap = n
                    .min(self.size.saturating_sub(self.pos))
                    .min(plausible(self.compressed));
                let mut v = Vec::with_capacity(cap as usize);
                r.take(n)
                    .read_to_end(&mut v)
                    .map_err(|e| format!("decompressing a chunk: {e}"))?;
                if v.len() as u64 != n {
                    return Err(short());
                }
                v
            }
        };
        self.pos += n;
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// A bag of two channels, messages of 1 byte to 300 kB (several per chunk and chunks
    /// smaller than one message), written by the mcap crate with `compression`.
    fn bag(compression: Option<::mcap::Compression>) -> Vec<u8> {
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut w = ::mcap::WriteOptions::new()
            .compression(compression)
            .chunk_size(Some(64 * 1024))
            .create(&mut buf)
            .unwrap();
        let ids: Vec<u16> = ["/a", "/b"]
            .iter()
            .map(|t| w.add_channel(0, t, "cdr", &BTreeMap::new()).unwrap())
            .collect();
        for k in 0..40u32 {
            let len = [1usize, 700, 20_000, 300_000][k as usize % 4];
            let data: Vec<u8> = (0..len).map(|i| (i as u32 * 31 + k) as u8).collect();
            let header = ::mcap::records::MessageHeader {
                channel_id: ids[k as usize % 2],
                sequence: k,
                log_time: k as u64,
                publish_time: k as u64,
            };
            w.write_to_known_channel(&header, &data).unwrap();
        }
        w.finish().unwrap();
        drop(w);
        buf.into_inner()
    }

    /// Every message read by a cursor (whole, and as a 100-byte prefix) equals what the mcap
    /// crate's own `seek_message` gives, for each compression of the specification.
    #[test]
    fn cursor_reads_what_the_mcap_crate_reads() {
        use ::mcap::Compression::{Lz4, Zstd};
        for c in [None, Some(Zstd), Some(Lz4)] {
            let map = bag(c);
            let summary = ::mcap::Summary::read(&map).unwrap().unwrap();
            assert!(summary.chunk_indexes.len() > 5, "{c:?}: several chunks");
            let mut seen = 0;
            for ci in &summary.chunk_indexes {
                let mut entries: Vec<_> = summary
                    .read_message_indexes(&map, ci)
                    .unwrap()
                    .into_iter()
                    .flat_map(|(ch, v)| v.into_iter().map(move |e| (e, ch.id)))
                    .collect();
                entries.sort_by_key(|(e, _)| e.offset);
                let mut cur = Cursor::open(&map, ci).unwrap();
                let mut pre = Cursor::open(&map, ci).unwrap();
                for (e, id) in entries {
                    let want = summary.seek_message(&map, ci, &e).unwrap();
                    let m = cur.message(e.offset, u64::MAX).unwrap();
                    assert_eq!((m.channel, m.len), (id, want.data.len() as u64));
                    assert_eq!(m.data, &*want.data, "{c:?} offset {}", e.offset);
                    let p = pre.message(e.offset, 100).unwrap();
                    assert_eq!(p.data, &want.data[..want.data.len().min(100)]);
                    let w = whole(&map, ci, e.offset).unwrap();
                    assert_eq!((w.channel, &w.data[..]), (id, &*want.data));
                    seen += 1;
                }
            }
            assert_eq!(seen, 40, "{c:?}");
        }
    }

    /// Offsets that point between records, past the chunk or backwards are errors.
    #[test]
    fn bad_offsets_are_errors() {
        let map = bag(Some(::mcap::Compression::Zstd));
        let summary = ::mcap::Summary::read(&map).unwrap().unwrap();
        let ci = &summary.chunk_indexes[0];
        let first = summary.read_message_indexes(&map, ci).unwrap();
        let at = first.values().flatten().map(|e| e.offset).min().unwrap();
        let mut cur = Cursor::open(&map, ci).unwrap();
        assert!(cur.message(at + 1, u64::MAX).is_err(), "inside a record");
        let mut cur = Cursor::open(&map, ci).unwrap();
        assert!(
            cur.message(ci.uncompressed_size + 10, 10).is_err(),
            "past the end"
        );
        let mut cur = Cursor::open(&map, ci).unwrap();
        cur.message(at, u64::MAX).unwrap();
        assert!(cur.message(at, u64::MAX).is_err(), "backwards");
        // An offset past the chunk's stated size (found by the fuzzer: the size arithmetic
        // underflowed).
        let mut cur = Cursor::open(&map, ci).unwrap();
        cur.size = at - 1;
        assert!(cur.message(at, 10).is_err(), "past the stated size");
        let mut moved = ci.clone();
        moved.chunk_start_offset += 1;
        assert!(Cursor::open(&map, &moved).is_err(), "not a chunk");
    }
}
