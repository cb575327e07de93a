//! A check of a bag's summary section before the `mcap` crate reads it: every record of the
//! section must end before the footer. The crate's reader asks for a record's stated length
//! up front, so a 3 kB bag whose summary record claims 3.5 GB made it allocate and zero
//! 3.5 GB (found by the `mcap` fuzz target).

/// Bytes of the footer record (opcode, length, two offsets, CRC) and the closing magic.
const FOOTER_AND_MAGIC: usize = 1 + 8 + 8 + 8 + 4 + 8;

/// `Err` naming the first summary record that runs past the footer (or a summary start past
/// it). A file without a readable footer or summary passes: the crate's reader says what is
/// wrong with it.
pub(super) fn check(map: &[u8]) -> Result<(), String> {
    let Ok(footer) = ::mcap::read::footer(map) else {
        return Ok(());
    };
    if footer.summary_start == 0 || map.len() < FOOTER_AND_MAGIC {
        return Ok(());
    }
    let end = (map.len() - FOOTER_AND_MAGIC) as u64;
    let mut pos = footer.summary_start;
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
    }
}
