//! An accessor's elements as dense bytes, as the Khronos glTF 2.0 specification defines them
//! for sparse accessors and accessors without a buffer view (§3.6.2.3, "Sparse Accessors"):
//! the base — the elements in the accessor's `bufferView`, or zeros when it has none — with
//! `sparse.count` of its elements replaced. `sparse.indices` (tightly packed `UNSIGNED_BYTE`,
//! `UNSIGNED_SHORT` or `UNSIGNED_INT` from its `byteOffset` in its `bufferView`, strictly
//! increasing, each below the accessor's `count`) say which, `sparse.values` (as many tightly
//! packed elements of the accessor's type, from its `byteOffset` in its `bufferView`) what
//! with.
//!
//! This is the one place that does it: the loader (`accessors`) reads every accessor that is
//! sparse or has no buffer view through [`dense`], and so does the preserving writer
//! (`output::gltf::preserve`), which copies such accessors dense. Each finds the bytes of the
//! views in its own buffers and words a [`SparseError`] with [`SparseError::message`], which
//! names the accessor.

use super::document::{index, UNSIGNED_BYTE, UNSIGNED_INT, UNSIGNED_SHORT};
use serde_json::Value;
use std::ops::Range;

/// An accessor's `sparse` object, its fields read and typed ([`Sparse::parse`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Sparse {
    /// `sparse.count`: how many elements are replaced.
    pub(crate) count: u64,
    /// `sparse.indices.bufferView`.
    pub(crate) indices_view: usize,
    /// `sparse.indices.byteOffset` (0 when missing).
    pub(crate) indices_offset: u64,
    /// Bytes of one index (from `sparse.indices.componentType`).
    pub(crate) index_size: usize,
    /// `sparse.values.bufferView`.
    pub(crate) values_view: usize,
    /// `sparse.values.byteOffset` (0 when missing).
    pub(crate) values_offset: u64,
}

/// Which of a sparse accessor's two arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Part {
    Indices,
    Values,
}

impl Part {
    fn name(self) -> &'static str {
        match self {
            Part::Indices => "indices",
            Part::Values => "values",
        }
    }
}

/// Why a sparse accessor (or one without a buffer view) cannot be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum SparseError {
    /// A field of `sparse` (its path, e.g. `sparse.indices.bufferView`) is missing or not of
    /// its type.
    Field(&'static str),
    /// `sparse.indices.componentType` is not an unsigned integer type.
    IndexType(u64),
    /// `sparse.count` is more than the accessor's `count`.
    CountOverAccessor { sparse: u64, accessor: u64 },
    /// The indices or values (`length` bytes from `offset`) run past the end of their
    /// buffer view (`view`, of `view_len` bytes).
    PastView {
        part: Part,
        view: usize,
        offset: u64,
        length: Option<u64>,
        view_len: u64,
    },
    /// Index `j` of the sparse indices is `index`, not below the accessor's `count`.
    IndexOutOfRange { j: u64, index: u64, count: u64 },
    /// Index `j` of the sparse indices is `index`, not above the one before it (`previous`).
    NotIncreasing { j: u64, index: u64, previous: u64 },
    /// The dense elements (`count` of `size` bytes) do not fit in memory.
    TooLarge { count: u64, size: usize },
}

impl SparseError {
    /// The error as a sentence about accessor `i`, in the loader's wording.
    pub(crate) fn message(&self, i: usize) -> String {
        match *self {
            SparseError::Field(field) => {
                format!("accessor {i} is sparse without a valid {field}")
            }
            SparseError::IndexType(t) => format!(
                "accessor {i} has sparse.indices.componentType {t}; expected UNSIGNED_BYTE \
                 (5121), UNSIGNED_SHORT (5123) or UNSIGNED_INT (5125)"
            ),
            SparseError::CountOverAccessor { sparse, accessor } => {
                format!("accessor {i} has sparse.count {sparse}, more than its count {accessor}")
            }
            SparseError::PastView {
                part,
                view,
                offset,
                length,
                view_len,
            } => {
                let length = length.map_or("too many".into(), |l| l.to_string());
                format!(
                    "accessor {i}'s sparse {} ({length} bytes, offset {offset}) run past the \
                     end of bufferView {view} ({view_len} bytes)",
                    part.name()
                )
            }
            SparseError::IndexOutOfRange { j, index, count } => {
                format!("accessor {i}'s sparse index {j} is {index}, not below its count {count}")
            }
            SparseError::NotIncreasing { j, index, previous } => format!(
                "accessor {i}'s sparse indices do not strictly increase: index {j} is {index}, \
                 after {previous}"
            ),
            SparseError::TooLarge { count, size } => format!(
                "accessor {i} ({count} elements of {size} bytes) is too large to hold in memory"
            ),
        }
    }
}

impl Sparse {
    /// Reads the `sparse` object of an accessor of `count` elements.
    pub(crate) fn parse(sparse: &Value, count: u64) -> Result<Sparse, SparseError> {
        let n = sparse
            .get("count")
            .and_then(Value::as_u64)
            .ok_or(SparseError::Field("sparse.count"))?;
        if n > count {
            return Err(SparseError::CountOverAccessor {
                sparse: n,
                accessor: count,
            });
        }
        let part = |key: &str, view: &'static str, offset: &'static str| {
            let p = sparse
                .get(key)
                .filter(|p| p.is_object())
                .ok_or(SparseError::Field(view))?;
            let v = index(p, "bufferView").ok_or(SparseError::Field(view))?;
            let o = p
                .get("byteOffset")
                .map_or(Some(0), Value::as_u64)
                .ok_or(SparseError::Field(offset))?;
            Ok((p, v, o))
        };
        let (indices, indices_view, indices_offset) = part(
            "indices",
            "sparse.indices.bufferView",
            "sparse.indices.byteOffset",
        )?;
        let t = indices
            .get("componentType")
            .and_then(Value::as_u64)
            .ok_or(SparseError::Field("sparse.indices.componentType"))?;
        let index_size = match u32::try_from(t) {
            Ok(UNSIGNED_BYTE) => 1,
            Ok(UNSIGNED_SHORT) => 2,
            Ok(UNSIGNED_INT) => 4,
            _ => return Err(SparseError::IndexType(t)),
        };
        let (_, values_view, values_offset) = part(
            "values",
            "sparse.values.bufferView",
            "sparse.values.byteOffset",
        )?;
        Ok(Sparse {
            count: n,
            indices_view,
            indices_offset,
            index_size,
            values_view,
            values_offset,
        })
    }

    /// Where the indices and the values (elements of `size` bytes) lie in their buffer views,
    /// of `indices_view_len` and `values_view_len` bytes: byte ranges of each view.
    pub(crate) fn ranges(
        &self,
        size: usize,
        indices_view_len: u64,
        values_view_len: u64,
    ) -> Result<(Range<u64>, Range<u64>), SparseError> {
        let range = |part, view, offset: u64, each: usize, view_len: u64| {
            let length = self.count.checked_mul(each as u64);
            let end = length.and_then(|l| l.checked_add(offset));
            match end.filter(|&end| end <= view_len) {
                Some(end) => Ok(offset..end),
                None => Err(SparseError::PastView {
                    part,
                    view,
                    offset,
                    length,
                    view_len,
                }),
            }
        };
        Ok((
            range(
                Part::Indices,
                self.indices_view,
                self.indices_offset,
                self.index_size,
                indices_view_len,
            )?,
            range(
                Part::Values,
                self.values_view,
                self.values_offset,
                size,
                values_view_len,
            )?,
        ))
    }

    /// [`Sparse::ranges`] for views in memory: the indices' and the values' bytes in the bytes
    /// of their buffer views.
    pub(crate) fn parts<'v>(
        &self,
        size: usize,
        indices_view: &'v [u8],
        values_view: &'v [u8],
    ) -> Result<(&'v [u8], &'v [u8]), SparseError> {
        let (i, v) = self.ranges(size, indices_view.len() as u64, values_view.len() as u64)?;
        // Both ranges end inside their views, so they fit in usize.
        let cut = |bytes: &'v [u8], r: Range<u64>| bytes.get(r.start as usize..r.end as usize);
        match (cut(indices_view, i), cut(values_view, v)) {
            (Some(i), Some(v)) => Ok((i, v)),
            _ => Err(SparseError::Field("sparse")),
        }
    }
}

/// The substitutions of a sparse accessor: `sparse`, its indices' bytes and its values' bytes
/// (exactly the ranges [`Sparse::ranges`] gives).
pub(crate) type Substitutions<'s> = (&'s Sparse, &'s [u8], &'s [u8]);

/// The `count` elements (`size` bytes each) of an accessor, back to back: `base`'s (element
/// `k`'s bytes in its buffer view, `count` of them: the readers' checked elements, passed as a
/// function so that this file depends on the document alone), or zeros without one, with the
/// substitutions of a sparse accessor applied. Every sparse index is checked (below `count`,
/// strictly increasing) before the elements are allocated.
pub(crate) fn dense<'e>(
    count: u64,
    size: usize,
    base: Option<impl Fn(usize) -> Option<&'e [u8]>>,
    sparse: Option<Substitutions<'_>>,
) -> Result<Vec<u8>, SparseError> {
    let index = |bytes: &[u8]| match *bytes {
        [a] => u64::from(a),
        [a, b] => u64::from(u16::from_le_bytes([a, b])),
        [a, b, c, d] => u64::from(u32::from_le_bytes([a, b, c, d])),
        _ => u64::MAX,
    };
    if let Some((s, indices, values)) = sparse {
        let short = |part, bytes: &[u8], each: usize| SparseError::PastView {
            part,
            view: match part {
                Part::Indices => s.indices_view,
                Part::Values => s.values_view,
            },
            offset: 0,
            length: s.count.checked_mul(each as u64),
            view_len: bytes.len() as u64,
        };
        // `Sparse::parse` refused a sparse count over the accessor's.
        debug_assert!(s.count <= count, "sparse.count was checked against the accessor's");
        // The callers pass exactly the ranges of `Sparse::ranges`; checked again so that
        // every index and value below is there.
        if (indices.len() as u64) < s.count.saturating_mul(s.index_size as u64) {
            return Err(short(Part::Indices, indices, s.index_size));
        }
        if (values.len() as u64) < s.count.saturating_mul(size as u64) {
            return Err(short(Part::Values, values, size));
        }
        let mut previous = None;
        for (j, at) in indices
            .chunks_exact(s.index_size.max(1))
            .take(s.count as usize)
            .enumerate()
        {
            let (j, k) = (j as u64, index(at));
            if k >= count {
                return Err(SparseError::IndexOutOfRange { j, index: k, count });
            }
            if let Some(previous) = previous.filter(|&p| k <= p) {
                return Err(SparseError::NotIncreasing {
                    j,
                    index: k,
                    previous,
                });
            }
            previous = Some(k);
        }
    }
    let too_large = SparseError::TooLarge { count, size };
    let total = count
        .checked_mul(size as u64)
        .filter(|&t| t <= isize::MAX as u64)
        .ok_or(too_large.clone())? as usize;
    let mut out = Vec::new();
    out.try_reserve_exact(total)
        .map_err(|_| too_large.clone())?;
    match base {
        Some(element) => {
            for k in 0..count as usize {
                // Both callers check the base's layout for `count` elements first.
                out.extend_from_slice(element(k).ok_or(SparseError::Field("bufferView"))?);
            }
        }
        None => out.resize(total, 0),
    }
    if let Some((s, indices, values)) = sparse {
        let pairs = indices
            .chunks_exact(s.index_size.max(1))
            .zip(values.chunks_exact(size.max(1)))
            .take(s.count as usize);
        for (at, value) in pairs {
            // Checked above: k < count, so the element is inside `out`.
            let k = index(at) as usize;
            if let Some(element) = out.get_mut(k * size..(k + 1) * size) {
                element.copy_from_slice(value);
            }
        }
    }
    Ok(out)
}
