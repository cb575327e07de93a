//! Fuzz the LZF decompressor of PCD `binary_compressed`: corrupt streams are errors, and
//! compressing any input then decompressing it gives the input back.
#![no_main]

use autolabel::io::lzf;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() >= 2 {
        let expected = u16::from_le_bytes([data[0], data[1]]) as usize;
        if let Ok(out) = lzf::decompress(&data[2..], expected) {
            assert_eq!(out.len(), expected);
        }
    }
    let c = lzf::compress(data);
    assert_eq!(lzf::decompress(&c, data.len()).as_deref(), Ok(data));
});
