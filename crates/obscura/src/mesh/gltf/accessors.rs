//! Accessors: the checked byte range of every element of an accessor inside its buffer view
//! and buffer, its values as numbers, and the loader's readers of positions, texture
//! coordinates and indices.
//!
//! Implements, of the Khronos glTF 2.0 specification: buffer views (§3.6.1.2, `byteOffset`,
//! `byteLength`, `byteStride`), accessors (§3.6.2: component types, element types, element
//! layout) and the normalized-integer rules (§3.11). [`view_bytes`] and [`elements`] are the one
//! place that turns offsets, strides and counts into byte ranges; the loader, the preserving
//! writer and the strict checker each word their own errors around them.

use super::buffers::Buffers;
use super::document::{Accessor, Primitive, Root};
use super::{at, error, syntax};
use crate::mesh::{LoadError, LoadErrorKind};
use std::path::Path;

pub(crate) const BYTE: u32 = 5120;
pub(crate) const UNSIGNED_BYTE: u32 = 5121;
pub(crate) const SHORT: u32 = 5122;
pub(crate) const UNSIGNED_SHORT: u32 = 5123;
pub(crate) const UNSIGNED_INT: u32 = 5125;
pub(crate) const FLOAT: u32 = 5126;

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
    let end = offset
        .checked_add(length)
        .filter(|&end| end <= buffer.len() as u64)?;
    buffer.get(offset as usize..end as usize)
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
    let past = LayoutError::PastView { stride };
    let end = span
        .and_then(|s| s.checked_add(offset))
        .filter(|&end| end <= view.len() as u64)
        .ok_or(past)?;
    // Both are ≤ view.len(), so they fit in usize.
    let data = view.get(offset as usize..end as usize).ok_or(past)?;
    Ok(Elements {
        data,
        stride: stride as usize,
        count: count as usize,
        size,
    })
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

    /// Checks accessor `i`'s whole byte range against its buffer view and buffer, and returns
    /// the bytes it covers.
    pub(super) fn elements(&mut self, i: usize) -> Result<Elements<'_>, LoadError> {
        let path = self.path;
        let doc = self.doc;
        let accessor = self.accessor(i)?;
        let here = at("accessor", i);
        if accessor.sparse.is_some() {
            return Err(error(
                path,
                here,
                LoadErrorKind::Other("sparse accessors are not supported".into()),
            ));
        }
        let Some(v) = accessor.buffer_view else {
            return Err(error(
                path,
                here,
                LoadErrorKind::Other(
                    "accessors without a bufferView (all zeros) are not supported".into(),
                ),
            ));
        };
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
        let Some(view) = doc.buffer_views.get(v) else {
            return Err(syntax(
                path,
                here,
                format!(
                    "accessor {i} uses bufferView {v}, which does not exist (the file has {})",
                    doc.buffer_views.len()
                ),
            ));
        };
        let data = self.buffers.get(view.buffer)?;
        let Some(view_data) = view_bytes(data, view.byte_offset, view.byte_length) else {
            return Err(syntax(
                path,
                at("bufferView", v),
                format!(
                    "bufferView {v} (offset {}, length {}) runs past the end of buffer {} \
                     ({} bytes)",
                    view.byte_offset,
                    view.byte_length,
                    view.buffer,
                    data.len()
                ),
            ));
        };
        elements(
            view_data,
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
        })
    }

    /// Appends accessor `i`'s positions, mapped by `transform` (into world space); returns how
    /// many.
    pub(super) fn read_positions(
        &mut self,
        i: usize,
        transform: impl Fn([f64; 3]) -> [f64; 3],
        out: &mut Vec<[f64; 3]>,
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
        let elements = self.elements(i)?;
        let component = elements.size / 3;
        out.reserve(elements.count);
        for k in 0..elements.count {
            let Some(e) = elements.element(k) else {
                debug_assert!(false, "checked accessor element {k} is out of range");
                return Err(error(path, at("accessor", i), LoadErrorKind::Truncated));
            };
            let c = |axis: usize| {
                let b = e.get(axis * component..).unwrap_or_default();
                read_component(b, component_type, normalized)
            };
            let p = transform([c(0), c(1), c(2)]);
            if !p.iter().all(|x| x.is_finite()) {
                return Err(error(path, at("accessor", i), LoadErrorKind::NonFinite));
            }
            out.push(p);
        }
        Ok(elements.count)
    }

    /// Appends the primitive's `TEXCOORD_0` (one per vertex) to `out`; `None` if it has none or
    /// it cannot be read (`out` is then abandoned by the caller).
    pub(super) fn read_uvs(
        &mut self,
        primitive: &Primitive,
        vertex_count: usize,
        out: &mut Vec<[f32; 2]>,
    ) -> Option<()> {
        let &i = primitive.attributes.get("TEXCOORD_0")?;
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
        let elements = self.elements(i).ok()?;
        let component = elements.size / 2;
        out.reserve(elements.count);
        for k in 0..elements.count {
            let e = elements.element(k)?;
            let c = |axis: usize| {
                let b = e.get(axis * component..).unwrap_or_default();
                read_component(b, component_type, normalized) as f32
            };
            let uv = [c(0), c(1)];
            if !uv.iter().all(|x| x.is_finite()) {
                return None;
            }
            out.push(uv);
        }
        Some(())
    }

    /// Reads index accessor `i`, checking every index against `vertex_count`.
    pub(super) fn read_indices(
        &mut self,
        i: usize,
        vertex_count: usize,
    ) -> Result<Vec<u32>, LoadError> {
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
        let elements = self.elements(i)?;
        let mut out = Vec::with_capacity(elements.count);
        for k in 0..elements.count {
            let Some(e) = elements.element(k) else {
                debug_assert!(false, "checked accessor element {k} is out of range");
                return Err(error(path, at("accessor", i), LoadErrorKind::Truncated));
            };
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
            out.push(index);
        }
        Ok(out)
    }

    /// The float `SCALAR` values of accessor `i`, as stored (for `_AO` and the like); `what`
    /// names the attribute in the error when the accessor is not of that type.
    pub(super) fn read_float_scalars(
        &mut self,
        i: usize,
        what: &str,
    ) -> Result<Vec<f32>, LoadError> {
        let path = self.path;
        let accessor = self.accessor(i)?;
        let float_scalar = accessor.kind == "SCALAR" && accessor.component_type == FLOAT;
        let elements = self.elements(i)?;
        if !float_scalar {
            return Err(error(
                path,
                None,
                LoadErrorKind::Other(format!("{what} is not a float SCALAR")),
            ));
        }
        Ok((0..elements.count)
            .filter_map(|k| elements.element(k))
            .map(|e| f32::from_le_bytes([e[0], e[1], e[2], e[3]]))
            .collect())
    }
}
