//! A minimal `.npy` (NumPy format version 1.0) writer for int64 N x 2 arrays.

/// The bytes of a C-order little-endian int64 array of shape `(rows.len(), 2)`.
///
/// Layout (NumPy format 1.0): the magic `\x93NUMPY`, version bytes `1 0`, a little-endian u16
/// header length, then the header dict padded with spaces and ended by `\n` so that the data
/// starts at a multiple of 64 bytes, then the data.
pub fn encode_i64_pairs(rows: &[[i64; 2]]) -> Vec<u8> {
    let dict = format!(
        "{{'descr': '<i8', 'fortran_order': False, 'shape': ({}, 2), }}",
        rows.len()
    );
    // 10 bytes of preamble + dict + padding + '\n' must be a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    let pad = (64 - unpadded % 64) % 64;
    let header_len = dict.len() + pad + 1;
    let mut out = Vec::with_capacity(10 + header_len + rows.len() * 16);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header_len as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.extend(std::iter::repeat_n(b' ', pad));
    out.push(b'\n');
    for r in rows {
        out.extend_from_slice(&r[0].to_le_bytes());
        out.extend_from_slice(&r[1].to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_matches_numpy_save() {
        // python -c "import numpy as np, io; b = io.BytesIO();
        //   np.save(b, np.array([[1, 2], [3, -4]], dtype='<i8')); print(b.getvalue()[:128])"
        // numpy 2.x writes a 118-byte dict padded to a 128-byte header:
        let bytes = encode_i64_pairs(&[[1, 2], [3, -4]]);
        let header =
            b"\x93NUMPY\x01\x00v\x00{'descr': '<i8', 'fortran_order': False, 'shape': (2, 2), }";
        assert_eq!(&bytes[..header.len()], header);
        assert_eq!(bytes.len(), 128 + 32);
        assert!(bytes[header.len()..127].iter().all(|&b| b == b' '));
        assert_eq!(bytes[127], b'\n');
        assert_eq!(&bytes[128..136], &1i64.to_le_bytes());
        assert_eq!(&bytes[152..160], &(-4i64).to_le_bytes());
        // An empty array keeps shape (0, 2).
        let e = encode_i64_pairs(&[]);
        assert_eq!(e.len(), 128);
        assert!(String::from_utf8_lossy(&e).contains("'shape': (0, 2)"));
    }
}
