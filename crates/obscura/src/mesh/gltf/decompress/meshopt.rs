//! `EXT_meshopt_compression` (and its Khronos successor `KHR_meshopt_compression`): buffer
//! views whose bytes are meshoptimizer-encoded, decoded back to the plain bytes the view
//! describes.
//!
//! Implements the extension's specification (KhronosGroup/glTF `extensions/2.0/Vendor/
//! EXT_meshopt_compression`): the `buffer`, `byteOffset`, `byteLength`, `byteStride`, `count`,
//! `mode` (`ATTRIBUTES`, `TRIANGLES`, `INDICES`) and `filter` (`NONE`, `OCTAHEDRAL`,
//! `QUATERNION`, `EXPONENTIAL`, and `COLOR` of the KHR version) fields, with the stride rules
//! of each mode and filter checked before anything is decoded. The decoding itself is
//! meshoptimizer's (`meshopt` crate, the C++ library compiled in): its decoders are written
//! for untrusted input (they return an error on malformed data and never read or write out
//! of bounds) and are fuzzed upstream. A port of the decoders (about 600 lines of C++) was
//! weighed against the crate: the crate compiles all of meshoptimizer (21 C++ files) once (its
//! cost: docs/measured-choices.md), and its decoders are the reference.

use meshopt::ffi;

/// The decoded bytes of one compressed buffer view: `count × byteStride` bytes.
///
/// `encoded` are the compressed bytes (the extension's `byteOffset`/`byteLength` in its
/// `buffer`). Errors are messages for the caller to place (they name the field at fault).
pub(super) fn decode_view(
    encoded: &[u8],
    count: usize,
    stride: usize,
    mode: &str,
    filter: &str,
) -> Result<Vec<u8>, String> {
    match mode {
        "ATTRIBUTES" => {
            if stride == 0 || !stride.is_multiple_of(4) || stride > 256 {
                return Err(format!(
                    "mode ATTRIBUTES needs a byteStride that is a multiple of 4 up to 256, not \
                     {stride}"
                ));
            }
        }
        "TRIANGLES" | "INDICES" => {
            if stride != 2 && stride != 4 {
                return Err(format!(
                    "mode {mode} needs a byteStride of 2 or 4, not {stride}"
                ));
            }
            if mode == "TRIANGLES" && !count.is_multiple_of(3) {
                return Err(format!(
                    "mode TRIANGLES needs a count divisible by 3, not {count}"
                ));
            }
            if filter != "NONE" {
                return Err(format!("mode {mode} allows no filter, not {filter}"));
            }
        }
        _ => return Err(format!("unknown mode {mode:?}")),
    }
    let size = count
        .checked_mul(stride)
        .filter(|&s| s <= super::MAX_DECODED_BYTES)
        .ok_or_else(|| format!("{count} elements of {stride} bytes are too many to decode"))?;
    let mut out = vec![0u8; size];
    let decode = match mode {
        "ATTRIBUTES" => ffi::meshopt_decodeVertexBuffer,
        "TRIANGLES" => ffi::meshopt_decodeIndexBuffer,
        _ => ffi::meshopt_decodeIndexSequence,
    };
    // SAFETY: `out` holds exactly `count * stride` bytes, the size each decoder writes for
    // `count` elements of `stride` bytes; `encoded` is a valid slice of `encoded.len()` bytes,
    // and the decoders read no byte past it (meshoptimizer's contract for untrusted input).
    let code = unsafe {
        decode(
            out.as_mut_ptr().cast(),
            count,
            stride,
            encoded.as_ptr(),
            encoded.len(),
        )
    };
    if code != 0 {
        return Err(format!(
            "the {mode} data is malformed (meshoptimizer's decoder returned {code})"
        ));
    }
    let filter_fn = match (filter, stride) {
        ("NONE", _) => return Ok(out),
        ("OCTAHEDRAL", 4 | 8) => ffi::meshopt_decodeFilterOct,
        ("QUATERNION", 8) => ffi::meshopt_decodeFilterQuat,
        ("EXPONENTIAL", s) if s.is_multiple_of(4) => ffi::meshopt_decodeFilterExp,
        ("COLOR", 4 | 8) => ffi::meshopt_decodeFilterColor,
        ("OCTAHEDRAL" | "QUATERNION" | "EXPONENTIAL" | "COLOR", _) => {
            return Err(format!(
                "filter {filter} does not allow byteStride {stride}"
            ))
        }
        _ => return Err(format!("unknown filter {filter:?}")),
    };
    // SAFETY: `out` holds `count` elements of `stride` bytes, the layout the filter
    // transforms in place; the stride is one the filter accepts (checked just above).
    unsafe { filter_fn(out.as_mut_ptr().cast(), count, stride) };
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::decode_view;

    #[test]
    fn round_trips_an_encoded_vertex_buffer() {
        let vertices: Vec<[u16; 4]> = (0..100u16).map(|i| [i, i * 3, 7, i ^ 5]).collect();
        let encoded = meshopt::encode_vertex_buffer(&vertices).unwrap();
        let decoded = decode_view(&encoded, 100, 8, "ATTRIBUTES", "NONE").unwrap();
        let expected: Vec<u8> = vertices
            .iter()
            .flatten()
            .flat_map(|c| c.to_le_bytes())
            .collect();
        assert_eq!(decoded, expected);
    }

    #[test]
    fn round_trips_an_encoded_index_buffer() {
        let indices: Vec<u32> = vec![0, 1, 2, 2, 1, 3, 3, 1, 4];
        let encoded = meshopt::encode_index_buffer(&indices, 5).unwrap();
        let decoded = decode_view(&encoded, 9, 4, "TRIANGLES", "NONE").unwrap();
        let expected: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        assert_eq!(decoded, expected);
        let encoded = meshopt::encode_index_sequence(&indices, 5).unwrap();
        let decoded = decode_view(&encoded, 9, 4, "INDICES", "NONE").unwrap();
        assert_eq!(decoded, expected);
    }

    #[test]
    fn rejects_bad_strides_modes_filters_and_data() {
        assert!(decode_view(&[], 3, 6, "ATTRIBUTES", "NONE").is_err());
        assert!(decode_view(&[], 3, 3, "TRIANGLES", "NONE").is_err());
        assert!(decode_view(&[], 4, 2, "TRIANGLES", "NONE").is_err());
        assert!(decode_view(&[], 3, 2, "TRIANGLES", "OCTAHEDRAL").is_err());
        assert!(decode_view(&[], 3, 4, "POINTS", "NONE").is_err());
        assert!(decode_view(&[0xa0; 40], 3, 12, "ATTRIBUTES", "OCTAHEDRAL").is_err());
        assert!(decode_view(&[1, 2, 3], 3, 4, "ATTRIBUTES", "NONE").is_err());
    }
}
