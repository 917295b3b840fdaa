//! Accessors: the checked byte range of every element of an accessor inside its buffer view
//! and buffer, its values as numbers, and the loader's readers of positions, texture
//! coordinates and indices.
//!
//! Implements, of the Khronos glTF 2.0 specification: buffer views (§3.6.1.2, `byteOffset`,
//! `byteLength`, `byteStride`), accessors (§3.6.2: component types, element types, element
//! layout) and the normalized-integer rules (§3.11). [`view_bytes`] and [`elements`] are the one
//! place that turns offsets, strides and counts into byte ranges; the loader, the preserving
//! writer and the strict checker each word their own errors around them. Sparse accessors and
//! accessors without a buffer view (§3.6.2.3) are read dense through `super::sparse`.

use super::buffers::Buffers;
use super::document::{Accessor, BufferView, Primitive, Root};
use super::sparse::{self, Sparse, SparseError};
use super::{at, error, syntax};
use crate::mesh::ply::{Role, Sink};
use crate::mesh::{LoadError, LoadErrorKind, Location};
use std::ops::Range;
use std::path::Path;

pub(crate) use super::document::{BYTE, FLOAT, SHORT, UNSIGNED_BYTE, UNSIGNED_INT, UNSIGNED_SHORT};

/// Bytes of one component of a glTF `componentType`.
pub(crate) fn component_size(component_type: u32) -> Option<usize> {
    match component_type {
        BYTE | UNSIGNED_BYTE => Some(1),
        SHORT | UNSIGNED_SHORT => Some(2),
        UNSIGNED_INT | FLOAT => Some(4),
        _ => None,
    }
}

/// Components of a glTF accessor `type`.
pub(crate) fn component_count(kind: &str) -> Option<usize> {
    match kind {
        "SCALAR" => Some(1),
        "VEC2" => Some(2),
        "VEC3" => Some(3),
        "VEC4" | "MAT2" => Some(4),
        "MAT3" => Some(9),
        "MAT4" => Some(16),
        _ => None,
    }
}

/// One component as a float, with glTF's normalized-integer rules (§3.11) when `normalized`
/// (which `UNSIGNED_INT` never is).
pub(crate) fn read_component(bytes: &[u8], component_type: u32, normalized: bool) -> f64 {
    let b = |i: usize| bytes.get(i).copied().unwrap_or(0);
    match (component_type, normalized) {
        (FLOAT, _) => f64::from(f32::from_le_bytes([b(0), b(1), b(2), b(3)])),
        (BYTE, false) => f64::from(b(0) as i8),
        (BYTE, true) => (f64::from(b(0) as i8) / 127.0).max(-1.0),
        (UNSIGNED_BYTE, false) => f64::from(b(0)),
        (UNSIGNED_BYTE, true) => f64::from(b(0)) / 255.0,
        (SHORT, false) => f64::from(i16::from_le_bytes([b(0), b(1)])),
        (SHORT, true) => (f64::from(i16::from_le_bytes([b(0), b(1)])) / 32767.0).max(-1.0),
        (UNSIGNED_SHORT, false) => f64::from(u16::from_le_bytes([b(0), b(1)])),
        (UNSIGNED_SHORT, true) => f64::from(u16::from_le_bytes([b(0), b(1)])) / 65535.0,
        (UNSIGNED_INT, false) => f64::from(u32::from_le_bytes([b(0), b(1), b(2), b(3)])),
        _ => {
            debug_assert!(false, "component type {component_type} was not validated");
            f64::NAN
        }
    }
}

/// The bytes of a buffer view: `length` bytes from `offset` in its buffer's bytes; `None` when
/// they run past the end of the buffer.
pub(crate) fn view_bytes(buffer: &[u8], offset: u64, length: u64) -> Option<&[u8]> {
    let end = view_end(buffer.len() as u64, offset, length)?;
    buffer.get(offset as usize..end as usize)
}

/// [`view_bytes`] by lengths only: where the view ends in a buffer of `buffer_len` bytes;
/// `None` when it runs past the end.
pub(crate) fn view_end(buffer_len: u64, offset: u64, length: u64) -> Option<u64> {
    offset.checked_add(length).filter(|&end| end <= buffer_len)
}

/// Why an accessor's elements do not fit in its buffer view.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum LayoutError {
    /// The view's `byteStride` (this one) is smaller than one element.
    StrideTooSmall(u64),
    /// The last element ends past the end of the view (elements `stride` bytes apart).
    PastView { stride: u64 },
}

/// The checked bytes of an accessor: element `k` starts at `k * stride` in `data`.
pub(crate) struct Elements<'b> {
    data: &'b [u8],
    stride: usize,
    pub(crate) count: usize,
    /// Bytes of one element.
    pub(crate) size: usize,
}

/// The elements of an accessor in the view `view`: `count` elements of `size` bytes, the first
/// `offset` bytes into the view, `stride` bytes apart (tightly packed without one).
pub(crate) fn elements(
    view: &[u8],
    offset: u64,
    count: u64,
    size: usize,
    stride: Option<u64>,
) -> Result<Elements<'_>, LayoutError> {
    let (end, stride) = span(view.len() as u64, offset, count, size, stride)?;
    // Both are ≤ view.len(), so they fit in usize.
    let past = LayoutError::PastView { stride };
    let data = view.get(offset as usize..end as usize).ok_or(past)?;
    Ok(Elements {
        data,
        stride: stride as usize,
        count: count as usize,
        size,
    })
}

/// [`elements`] by lengths only, in a view of `view_len` bytes: where the elements end in the
/// view (they start at `offset`), and their stride.
pub(crate) fn span(
    view_len: u64,
    offset: u64,
    count: u64,
    size: usize,
    stride: Option<u64>,
) -> Result<(u64, u64), LayoutError> {
    let stride = stride.unwrap_or(size as u64);
    if stride < size as u64 {
        return Err(LayoutError::StrideTooSmall(stride));
    }
    // Bytes the accessor spans: (count − 1) strides and one element.
    let span = match count {
        0 => Some(0),
        c => (c - 1)
            .checked_mul(stride)
            .and_then(|s| s.checked_add(size as u64)),
    };
    let end = span
        .and_then(|s| s.checked_add(offset))
        .filter(|&end| end <= view_len)
        .ok_or(LayoutError::PastView { stride })?;
    Ok((end, stride))
}

/// A checked accessor: how many elements of how many bytes, and where they lie. A sparse
/// accessor or one without a buffer view has its elements made dense first
/// ([`sparse::dense`]); the others are read where they lie.
pub(super) struct Layout {
    /// The accessor's index.
    accessor: usize,
    /// Where its (base) elements lie in a buffer; `None` without a buffer view (zeros).
    base: Option<Place>,
    /// Its `sparse` object, checked.
    sparse: Option<Sparse>,
    pub(super) count: usize,
    /// Bytes of one element.
    pub(super) size: usize,
}

/// Where an accessor's elements lie in its buffer: element `k` starts at `start + k * stride`
/// of buffer `buffer`.
#[derive(Clone, Copy)]
struct Place {
    buffer: usize,
    start: u64,
    stride: u64,
}

impl Place {
    /// Bytes from the first element's start to the end of element `n − 1`, of `size` bytes.
    fn span(&self, n: usize, size: usize) -> u64 {
        match n {
            0 => 0,
            n => (n as u64 - 1) * self.stride + size as u64,
        }
    }
}

impl Elements<'_> {
    /// Element `k`'s bytes.
    pub(crate) fn element(&self, k: usize) -> Option<&[u8]> {
        let start = k.checked_mul(self.stride)?;
        self.data.get(start..start.checked_add(self.size)?)
    }

    /// Every component of every element, in order, as [`read_component`] reads it.
    pub(crate) fn values(&self, component_type: u32, normalized: bool) -> Vec<f64> {
        let component = component_size(component_type).unwrap_or(1);
        (0..self.count)
            .filter_map(|k| self.element(k))
            .flat_map(|e| e.chunks_exact(component))
            .map(|c| read_component(c, component_type, normalized))
            .collect()
    }
}

/// The accessors of a loaded document and the buffers they read, with the loader's errors.
pub(super) struct Accessors<'a> {
    path: &'a Path,
    doc: &'a Root,
    pub(super) buffers: Buffers<'a>,
}

impl<'a> Accessors<'a> {
    /// The accessors of `doc`, the file at `path` whose GLB BIN chunk is `bin`.
    pub(super) fn new(path: &'a Path, doc: &'a Root, bin: Option<&'a [u8]>) -> Self {
        Self::with_buffers(path, doc, Buffers::new(path, &doc.buffers, bin))
    }

    /// The accessors of `doc`, reading `buffers`.
    pub(super) fn with_buffers(path: &'a Path, doc: &'a Root, buffers: Buffers<'a>) -> Self {
        Accessors { path, doc, buffers }
    }

    /// Accessor `i`'s definition.
    pub(super) fn accessor(&self, i: usize) -> Result<&'a Accessor, LoadError> {
        self.doc.accessors.get(i).ok_or_else(|| {
            syntax(
                self.path,
                at("accessor", i),
                format!(
                    "accessor {i} does not exist (the file has {} accessors)",
                    self.doc.accessors.len()
                ),
            )
        })
    }

    /// Calls `f` with each element's bytes of the checked accessor `l`, in order. Elements in
    /// a buffer are read a block ([`Buffers::block`] bytes, or one element if that is longer)
    /// at a time; those of a sparse accessor or one without a buffer view are made dense first
    /// ([`Accessors::dense`]).
    pub(super) fn for_each_element(
        &mut self,
        l: &Layout,
        mut f: impl FnMut(&[u8]) -> Result<(), LoadError>,
    ) -> Result<(), LoadError> {
        let (Some(place), None) = (l.base, l.sparse) else {
            let dense = self.dense(l)?;
            for e in dense.chunks_exact(l.size.max(1)).take(l.count) {
                f(e)?;
            }
            return Ok(());
        };
        let per_block = (self.buffers.block / place.stride.max(1)).max(1) as usize;
        let mut k = 0;
        while k < l.count {
            let n = per_block.min(l.count - k);
            let start = place.start + k as u64 * place.stride;
            let data = self
                .buffers
                .range(place.buffer, start, place.span(n, l.size))?;
            let block = Elements {
                data,
                stride: place.stride as usize,
                count: n,
                size: l.size,
            };
            for j in 0..n {
                let Some(e) = block.element(j) else {
                    debug_assert!(false, "checked accessor element {} is out of range", k + j);
                    return Err(error(self.path, None, LoadErrorKind::Truncated));
                };
                f(e)?;
            }
            k += n;
        }
        Ok(())
    }

    /// Checks accessor `i`: its types, its whole byte range against its buffer view and
    /// buffer, and the fields of its `sparse` object; returns where its elements lie.
    pub(super) fn layout(&mut self, i: usize) -> Result<Layout, LoadError> {
        let path = self.path;
        let accessor = self.accessor(i)?;
        let here = at("accessor", i);
        let (Some(component), Some(components)) = (
            component_size(accessor.component_type),
            component_count(&accessor.kind),
        ) else {
            return Err(syntax(
                path,
                here,
                format!(
                    "accessor {i} has unknown componentType {} or type {:?}",
                    accessor.component_type, accessor.kind
                ),
            ));
        };
        let size = component * components;
        let sparse = accessor
            .sparse
            .as_ref()
            .map(|s| Sparse::parse(s, accessor.count))
            .transpose()
            .map_err(|e| syntax(path, here, e.message(i)))?;
        let base = match accessor.buffer_view {
            Some(v) => Some(self.base(i, v, size)?),
            None => None,
        };
        Ok(Layout {
            accessor: i,
            base,
            sparse,
            count: accessor.count as usize,
            size,
        })
    }

    /// Buffer view `v`, checked against its buffer; `user` says which accessor uses it and how
    /// (the error when it does not exist, placed at `here`).
    fn view(
        &mut self,
        v: usize,
        here: Option<Location>,
        user: impl FnOnce() -> String,
    ) -> Result<&'a BufferView, LoadError> {
        let path = self.path;
        let Some(view) = self.doc.buffer_views.get(v) else {
            return Err(syntax(
                path,
                here,
                format!(
                    "{} bufferView {v}, which does not exist (the file has {})",
                    user(),
                    self.doc.buffer_views.len()
                ),
            ));
        };
        let buffer_len = self.buffers.len(view.buffer)?;
        if view_end(buffer_len, view.byte_offset, view.byte_length).is_none() {
            return Err(syntax(
                path,
                at("bufferView", v),
                format!(
                    "bufferView {v} (offset {}, length {}) runs past the end of buffer {} \
                     ({} bytes)",
                    view.byte_offset, view.byte_length, view.buffer, buffer_len
                ),
            ));
        }
        Ok(view)
    }

    /// Where the elements of accessor `i` (of `size` bytes) lie in its buffer view `v`, checked
    /// against the view and its buffer.
    fn base(&mut self, i: usize, v: usize, size: usize) -> Result<Place, LoadError> {
        let path = self.path;
        let accessor = self.accessor(i)?;
        let here = at("accessor", i);
        let view = self.view(v, here.clone(), || format!("accessor {i} uses"))?;
        let (_, stride) = span(
            view.byte_length,
            accessor.byte_offset,
            accessor.count,
            size,
            view.byte_stride,
        )
        .map_err(|e| match e {
            LayoutError::StrideTooSmall(stride) => syntax(
                path,
                at("bufferView", v),
                format!("bufferView {v} has byteStride {stride}, less than accessor {i}'s element size {size}"),
            ),
            LayoutError::PastView { stride } => syntax(
                path,
                here,
                format!(
                    "accessor {i} ({} elements of {size} bytes, stride {stride}, offset {}) runs \
                     past the end of bufferView {v} ({} bytes)",
                    accessor.count, accessor.byte_offset, view.byte_length
                ),
            ),
        })?;
        Ok(Place {
            buffer: view.buffer,
            start: view.byte_offset + accessor.byte_offset,
            stride,
        })
    }

    /// The elements of the checked accessor `l`, back to back, as the specification defines
    /// them for a sparse accessor or one without a buffer view ([`sparse::dense`]): its base
    /// (or zeros) with its substitutions applied. Errors name the accessor (or the buffer view
    /// at fault).
    fn dense(&mut self, l: &Layout) -> Result<Vec<u8>, LoadError> {
        let path = self.path;
        let Layout {
            accessor: i,
            base,
            sparse,
            count,
            size,
        } = *l;
        let here = at("accessor", i);
        let sparse_error = |e: SparseError| syntax(path, here.clone(), e.message(i));
        // The indices and values are copied out (they are few), so that the base can be read
        // from the same buffers after them.
        let mut arrays = None;
        if let Some(s) = &sparse {
            let uses = |part: &str| format!("accessor {i}'s sparse {part} use");
            let indices_view = self.view(s.indices_view, here.clone(), || uses("indices"))?;
            let values_view = self.view(s.values_view, here.clone(), || uses("values"))?;
            let (ir, vr) = s
                .ranges(size, indices_view.byte_length, values_view.byte_length)
                .map_err(sparse_error)?;
            // Both ranges lie inside their views, which lie inside their buffers.
            let mut read = |view: &BufferView, r: Range<u64>| {
                let start = view.byte_offset + r.start;
                self.buffers
                    .range(view.buffer, start, r.end - r.start)
                    .map(<[u8]>::to_vec)
            };
            arrays = Some((read(indices_view, ir)?, read(values_view, vr)?));
        }
        let elements = match base {
            Some(p) => Some(Elements {
                data: self.buffers.range(p.buffer, p.start, p.span(count, size))?,
                stride: p.stride as usize,
                count,
                size,
            }),
            None => None,
        };
        let substitutions = sparse
            .as_ref()
            .zip(arrays.as_ref())
            .map(|(s, (indices, values))| (s, indices.as_slice(), values.as_slice()));
        let base = elements.as_ref().map(|e| move |k| e.element(k));
        sparse::dense(count as u64, size, base, substitutions).map_err(sparse_error)
    }

    /// Reads accessor `i`'s positions, mapped by `transform` (into world space), into `sink`
    /// as vertices `base..`; returns how many. A sink that does not want vertices (see
    /// [`Sink::wants`]) gets none: the accessor is checked but not read.
    pub(super) fn read_positions(
        &mut self,
        i: usize,
        transform: impl Fn([f64; 3]) -> [f64; 3],
        sink: &mut impl Sink,
        base: usize,
    ) -> Result<usize, LoadError> {
        let path = self.path;
        let accessor = self.accessor(i)?;
        let quantized = matches!(
            accessor.component_type,
            BYTE | UNSIGNED_BYTE | SHORT | UNSIGNED_SHORT
        );
        if accessor.kind != "VEC3" || !(accessor.component_type == FLOAT || quantized) {
            return Err(syntax(
                path,
                at("accessor", i),
                format!(
                    "POSITION accessor {i} is {:?} of componentType {}; expected VEC3 of FLOAT \
                     (or of integers, per KHR_mesh_quantization)",
                    accessor.kind, accessor.component_type
                ),
            ));
        }
        let (component_type, normalized) = (accessor.component_type, accessor.normalized);
        let layout = self.layout(i)?;
        if !sink.wants(Role::Vertex([0, 1, 2])) {
            return Ok(layout.count);
        }
        let component = layout.size / 3;
        sink.reserve_vertices(layout.count);
        let mut k = base;
        self.for_each_element(&layout, |e| {
            let c = |axis: usize| {
                let b = e.get(axis * component..).unwrap_or_default();
                read_component(b, component_type, normalized)
            };
            let p = transform([c(0), c(1), c(2)]);
            if !p.iter().all(|x| x.is_finite()) {
                return Err(error(path, at("accessor", i), LoadErrorKind::NonFinite));
            }
            sink.vertex(k, p);
            k += 1;
            Ok(())
        })?;
        Ok(layout.count)
    }

    /// Appends the primitive's UV set `set` (`TEXCOORD_n`, one per vertex) to `out`; `None` if
    /// it has none or it cannot be read (`out` is then abandoned by the caller).
    pub(super) fn read_uvs(
        &mut self,
        primitive: &Primitive,
        set: &str,
        vertex_count: usize,
        out: &mut Vec<[f32; 2]>,
    ) -> Option<()> {
        let &i = primitive.attributes.get(set)?;
        let accessor = self.accessor(i).ok()?;
        // FLOAT, or any of the integer types KHR_mesh_quantization allows (normalized or not;
        // unnormalized ones are read as their integer values, which a material's
        // KHR_texture_transform maps to texture space).
        let readable = matches!(
            accessor.component_type,
            FLOAT | BYTE | UNSIGNED_BYTE | SHORT | UNSIGNED_SHORT
        );
        if accessor.kind != "VEC2" || !readable || accessor.count != vertex_count as u64 {
            return None;
        }
        let (component_type, normalized) = (accessor.component_type, accessor.normalized);
        let layout = self.layout(i).ok()?;
        let component = layout.size / 2;
        out.reserve(layout.count);
        let path = self.path;
        self.for_each_element(&layout, |e| {
            let c = |axis: usize| {
                let b = e.get(axis * component..).unwrap_or_default();
                read_component(b, component_type, normalized) as f32
            };
            let uv = [c(0), c(1)];
            if !uv.iter().all(|x| x.is_finite()) {
                // Stops the read; the caller only sees that there are no UVs.
                return Err(error(path, at("accessor", i), LoadErrorKind::NonFinite));
            }
            out.push(uv);
            Ok(())
        })
        .ok()
    }

    /// Checks index accessor `i` (its type and byte range) and returns where its indices lie,
    /// for [`Accessors::read_indices`].
    pub(super) fn index_layout(&mut self, i: usize) -> Result<Layout, LoadError> {
        let path = self.path;
        let accessor = self.accessor(i)?;
        if accessor.kind != "SCALAR"
            || !matches!(
                accessor.component_type,
                UNSIGNED_BYTE | UNSIGNED_SHORT | UNSIGNED_INT
            )
        {
            return Err(syntax(
                path,
                at("accessor", i),
                format!(
                    "index accessor {i} is {:?} of componentType {}; expected SCALAR of \
                     UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                    accessor.kind, accessor.component_type
                ),
            ));
        }
        self.layout(i)
    }

    /// Reads the indices of index accessor `i` (laid out as `layout`, from
    /// [`Accessors::index_layout`]) in order into `each`, checking every one against
    /// `vertex_count` as it is read.
    pub(super) fn read_indices(
        &mut self,
        i: usize,
        layout: &Layout,
        vertex_count: usize,
        mut each: impl FnMut(u32),
    ) -> Result<(), LoadError> {
        let path = self.path;
        self.for_each_element(layout, |e| {
            let index = match e {
                [a] => u32::from(*a),
                [a, b] => u32::from(u16::from_le_bytes([*a, *b])),
                [a, b, c, d] => u32::from_le_bytes([*a, *b, *c, *d]),
                _ => u32::MAX,
            };
            if index as usize >= vertex_count {
                return Err(error(
                    path,
                    at("accessor", i),
                    LoadErrorKind::IndexOutOfRange {
                        index: i64::from(index),
                        vertices: vertex_count,
                    },
                ));
            }
            each(index);
            Ok(())
        })
    }

    /// The float `SCALAR` values of accessor `i`, as stored (for `_AO` and the like); `what`
    /// names the attribute in the error when the accessor is not of that type. An accessor
    /// without a buffer view, whose count no bytes in the file bound, may have at most `max`
    /// elements (its zeros are made in memory).
    pub(super) fn read_float_scalars(
        &mut self,
        i: usize,
        what: &str,
        max: usize,
    ) -> Result<Vec<f32>, LoadError> {
        let path = self.path;
        let accessor = self.accessor(i)?;
        let float_scalar = accessor.kind == "SCALAR" && accessor.component_type == FLOAT;
        if accessor.buffer_view.is_none() && accessor.count > max as u64 {
            return Err(error(
                path,
                at("accessor", i),
                LoadErrorKind::TooLarge {
                    what: "values",
                    count: accessor.count,
                    limit: max as u64,
                },
            ));
        }
        let layout = self.layout(i)?;
        if !float_scalar {
            return Err(error(
                path,
                None,
                LoadErrorKind::Other(format!("{what} is not a float SCALAR")),
            ));
        }
        let mut values = Vec::with_capacity(layout.count);
        self.for_each_element(&layout, |e| {
            values.push(f32::from_le_bytes([e[0], e[1], e[2], e[3]]));
            Ok(())
        })?;
        Ok(values)
    }
}
