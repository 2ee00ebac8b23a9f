//! One correction to the crate files `openusd` 0.6.0 writes: it stores every `token[]`
//! value as a token *array* (`VtArray<TfToken>`), also the children lists `primChildren`
//! and `propertyChildren`, which USD keeps as a token *vector* (`TfTokenVector`, crate
//! type 41): usd-core refuses such a file ("Invalid children found in primChildren
//! field"); and likewise `subLayers`, a string *vector* (`std::vector<std::string>`, type
//! 50) written as a string array, which usd-core ignores (a light layer without its
//! sublayer). Each pair of encodings lays out its payload alike (a 64-bit count, then
//! 32-bit token or string indices), so the fix is the type in those fields' value
//! representations.
//!
//! The crate format (public): a header (`PXR-USDC`, the version, the table of contents'
//! offset at byte 16); the table lists sections by name, start and size. The `FIELDS`
//! section is the field count (u64), the fields' token indices (integer-coded, a u64 size
//! and its bytes, kept as they are) and their value representations (a u64 size, then one
//! LZ4 block behind a chunk-count byte of 0): 64 bits each, the type in bits 48–55, the
//! array flag bit 63. The representations are rewritten there, and the sections after
//! them and the table of contents move by the difference in size.

use super::UsdError;
use std::io::Cursor;

/// Value types of a `TfTokenVector` and a `std::vector<std::string>` in the crate format.
const TOKEN_VECTOR: u64 = 41;
const STRING_VECTOR: u64 = 50;
/// The fields USD keeps as vectors, and the type of each.
const VECTOR_FIELDS: [(&str, u64); 5] = [
    ("primChildren", TOKEN_VECTOR),
    ("propertyChildren", TOKEN_VECTOR),
    ("variantChildren", TOKEN_VECTOR),
    ("variantSetChildren", TOKEN_VECTOR),
    ("subLayers", STRING_VECTOR),
];
const ARRAY_BIT: u64 = 1 << 63;
const TYPE_MASK: u64 = 0xff << 48;

fn bad(what: &str) -> UsdError {
    UsdError::Encode(format!("crate file: {what}"))
}

fn u64_at(bytes: &[u8], at: usize) -> Result<u64, UsdError> {
    bytes
        .get(at..at + 8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
        .ok_or_else(|| bad("truncated"))
}

fn put_u64(bytes: &mut [u8], at: usize, v: u64) {
    bytes[at..at + 8].copy_from_slice(&v.to_le_bytes());
}

/// `bytes` (a crate file) with its children and sublayer fields typed as vectors.
pub(crate) fn retype_children(bytes: Vec<u8>) -> Result<Vec<u8>, UsdError> {
    let file = openusd::usdc::CrateFile::open(Cursor::new(bytes.as_slice()))
        .map_err(|e| bad(&e.to_string()))?;
    let mut reps: Vec<u64> = file.fields.iter().map(|f| f.value_rep.0).collect();
    let mut changed = false;
    for (rep, field) in reps.iter_mut().zip(&file.fields) {
        let name = file.tokens.get(field.token_index).map(String::as_str);
        let vector = VECTOR_FIELDS.iter().find(|(n, _)| Some(*n) == name);
        if let (Some((_, ty)), true) = (vector, *rep & ARRAY_BIT != 0) {
            *rep = (*rep & !ARRAY_BIT & !TYPE_MASK) | (ty << 48);
            changed = true;
        }
    }
    if !changed {
        return Ok(bytes);
    }
    let fields = file
        .find_section("FIELDS")
        .ok_or_else(|| bad("no FIELDS section"))?;
    let (start, size) = (fields.start as usize, fields.size as usize);
    let toc = file.bootstrap.toc_offset as usize;
    drop(file);
    // FIELDS: count, integer-coded token indices (size + bytes), then the representations.
    let count = u64_at(&bytes, start)? as usize;
    if count != reps.len() {
        return Err(bad("field count"));
    }
    let tokens_size = u64_at(&bytes, start + 8)? as usize;
    let reps_at = start + 16 + tokens_size;
    let old_reps_size = u64_at(&bytes, reps_at)? as usize;
    let old_end = reps_at + 8 + old_reps_size;
    if old_end > start + size || toc < old_end {
        return Err(bad("FIELDS section layout"));
    }
    let raw: Vec<u8> = reps.iter().flat_map(|r| r.to_le_bytes()).collect();
    let mut block = vec![0u8];
    block.extend(lz4_flex::block::compress(&raw));
    let delta = block.len() as i64 - old_reps_size as i64;
    let mut out = Vec::with_capacity(bytes.len() + block.len());
    out.extend_from_slice(&bytes[..reps_at]);
    out.extend_from_slice(&(block.len() as u64).to_le_bytes());
    out.extend_from_slice(&block);
    out.extend_from_slice(&bytes[old_end..]);
    let shift = |v: usize| (v as i64 + delta) as usize;
    // The bootstrap's table offset, then every section's start (and FIELDS' size).
    let new_toc = shift(toc);
    put_u64(&mut out, 16, new_toc as u64);
    let sections = u64_at(&out, new_toc)? as usize;
    for k in 0..sections {
        let entry = new_toc + 8 + k * 32;
        let s = u64_at(&out, entry + 16)? as usize;
        if s > start {
            put_u64(&mut out, entry + 16, shift(s) as u64);
        } else if s == start {
            let sz = u64_at(&out, entry + 24)? as usize;
            put_u64(&mut out, entry + 24, shift(sz) as u64);
        }
    }
    Ok(out)
}
