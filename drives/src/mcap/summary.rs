//! A check of a bag's summary section before the `mcap` crate reads it: every record of the
//! section must end before the footer. The crate's reader asks for a record's stated length
//! up front, so a 3 kB bag whose summary record claims 3.5 GB made it allocate and zero
//! 3.5 GB (found by the `mcap` fuzz target).

/// Bytes of the footer record (opcode, length, two offsets, CRC) and the closing magic.
const FOOTER_AND_MAGIC: usize = 1 + 8 + 8 + 8 + 4 + 8;

/// The summary start of the footer at the end of `map` (read here, as the crate's summary
/// reader does, whatever the file's first bytes are), or `None` without a footer.
fn summary_start(map: &[u8]) -> Option<u64> {
    let at = map.len().checked_sub(FOOTER_AND_MAGIC)?;
    let f = &map[at..];
    let le = |b: &[u8]| u64::from_le_bytes(b.try_into().expect("8 bytes"));
    // Like the crate's reader: the opcode is checked, the stated length is not.
    (f[0] == ::mcap::records::op::FOOTER).then(|| le(&f[9..17]))
}

/// `Err` naming the first summary record that runs past the footer (or a summary start past
/// it). A file without a footer or summary passes: the crate's reader says what is wrong
/// with it.
pub(super) fn check(map: &[u8]) -> Result<(), String> {
    let Some(start) = summary_start(map).filter(|&s| s != 0) else {
        return Ok(());
    };
    let end = (map.len() - FOOTER_AND_MAGIC) as u64;
    let mut pos = start;
    if pos > end {
        return Err(format!(
            "the footer puts the summary at byte {pos}, past the footer (byte {end})"
        ));
    }
    while pos < end {
        let at = pos as usize;
        if end - pos < 9 {
            return Err(format!(
                "a summary record at byte {pos} is cut by the footer"
            ));
        }
        let len = u64::from_le_bytes(map[at + 1..at + 9].try_into().expect("8 bytes"));
        if len > end - pos - 9 {
            return Err(format!(
                "a summary record at byte {pos} claims {len} bytes, past the footer (byte {end})"
            ));
        }
        pos += 9 + len;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bag() -> Vec<u8> {
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut w = ::mcap::WriteOptions::new().create(&mut buf).unwrap();
        let ch = w.add_channel(0, "/a", "cdr", &Default::default()).unwrap();
        let header = ::mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 0,
            log_time: 1,
            publish_time: 1,
        };
        w.write_to_known_channel(&header, &[1, 2, 3]).unwrap();
        w.finish().unwrap();
        drop(w);
        buf.into_inner()
    }

    #[test]
    fn a_summary_record_longer_than_the_file_is_refused_before_the_crate_reads_it() {
        let good = bag();
        assert_eq!(check(&good), Ok(()));
        assert!(::mcap::Summary::read(&good).unwrap().is_some());
        // The first summary record's length set to 3.5 GB (what the fuzzer found).
        let start = ::mcap::read::footer(&good).unwrap().summary_start as usize;
        let mut bad = good.clone();
        bad[start + 1..start + 9].copy_from_slice(&3_536_258_457u64.to_le_bytes());
        let e = check(&bad).unwrap_err();
        assert!(e.contains("claims 3536258457 bytes"), "{e}");
        // A summary start past the footer.
        let mut bad = good.clone();
        let f = good.len() - FOOTER_AND_MAGIC + 9;
        bad[f..f + 8].copy_from_slice(&(good.len() as u64).to_le_bytes());
        assert!(check(&bad).unwrap_err().contains("past the footer"));
        // The same lie behind a damaged leading magic (the crate's summary reader does not
        // look at it; the second bag the fuzzer found).
        let mut bad = good.clone();
        bad[start + 1..start + 9].copy_from_slice(&4_172_955_877u64.to_le_bytes());
        bad[2] = b'4';
        assert!(check(&bad).unwrap_err().contains("claims 4172955877 bytes"));
    }
}
