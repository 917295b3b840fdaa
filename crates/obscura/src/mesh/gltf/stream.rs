//! A GLB or glTF read from disk accessor by accessor, its buffers never whole: for callers that
//! keep only part of a mesh larger than memory (the chunking pre-pass, `crate::tiles::stream`).
//!
//! The same reader as a load ([`super::parse`]): the same container walk ([`super::glb`],
//! reading only the 12-byte header and the 8-byte chunk headers of a GLB), the same document
//! and its checks, the same scene walk and world matrices, the same accessor checks and
//! decoding ([`super::accessors`]) and the same primitive assembly ([`super::scene`]), handed
//! to a [`Sink`] instead of a [`crate::mesh::Mesh`]. Only where the bytes come from differs:
//! the BIN chunk and external `.bin` files stay on disk, and each accessor is read from them
//! 1 MiB at a time ([`super::buffers::Buffers::in_files`]); `data:` URIs are decoded into
//! memory (they are part of the JSON text, which is held), and so are the elements of a sparse
//! accessor or one without a buffer view, made dense first (`super::sparse`). So the vertices,
//! their order and positions (bit for bit), the triangles, the dropped degenerate ones and the
//! errors are a load's, in the same order: a file a load refuses is refused with the load's
//! error.
//!
//! Not streamed: files whose geometry is compressed (`EXT_meshopt_compression`,
//! `KHR_meshopt_compression`, `KHR_draco_mesh_compression`), which are decoded in memory by
//! a load; [`GltfStream::open`] says so and the caller loads the file. Texture coordinates
//! are not read.

use super::{decompress_used, document, glb, scene};
use crate::mesh::ply::Sink;
use crate::mesh::{LoadError, LoadErrorKind, LoadOptions};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// A glTF file opened for streaming: its JSON document, checked as a load checks it, and
/// where its BIN chunk lies.
pub(crate) struct GltfStream {
    path: PathBuf,
    options: LoadOptions,
    glb: bool,
    doc: document::Root,
    value: serde_json::Value,
    bin: Option<std::ops::Range<u64>>,
    /// Bytes read at a time ([`super::buffers::Buffers::block`]); `None`: the default.
    block: Option<u64>,
}

impl GltfStream {
    /// Opens `path` (`binary`: named `.glb`; bytes that start with the GLB magic are read as
    /// GLB whatever the name, as by a load) and reads its container and JSON document.
    /// `Ok(Err(why))` for a file that does not stream (compressed geometry).
    pub(crate) fn open(
        path: &Path,
        binary: bool,
        options: &LoadOptions,
    ) -> Result<Result<GltfStream, String>, LoadError> {
        let io = |e: std::io::Error| LoadError::new(path, None, LoadErrorKind::Io(e.to_string()));
        let mut file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        let mut prefix = Vec::new();
        (&mut file).take(4).read_to_end(&mut prefix).map_err(io)?;
        let glb = binary || prefix.starts_with(glb::MAGIC);
        let (json, bin) = if glb {
            let mut failed = None;
            let u32_at = |offset: usize| {
                let mut b = [0u8; 4];
                let read = file
                    .seek(SeekFrom::Start(offset as u64))
                    .and_then(|_| file.read_exact(&mut b));
                match read {
                    Ok(()) => Some(u32::from_le_bytes(b)),
                    Err(e) => {
                        failed.get_or_insert(e);
                        None
                    }
                }
            };
            let ranges = glb::split_ranges(len, &prefix, u32_at, path);
            // A read that failed inside the file is an I/O error, not a short file.
            if let Some(e) = failed.filter(|e| e.kind() != std::io::ErrorKind::UnexpectedEof) {
                return Err(io(e));
            }
            let (json, bin) = ranges?;
            let mut text = vec![0u8; (json.end - json.start) as usize];
            file.seek(SeekFrom::Start(json.start)).map_err(io)?;
            file.read_exact(&mut text).map_err(io)?;
            (text, bin)
        } else {
            file.rewind().map_err(io)?;
            let mut text = Vec::new();
            file.read_to_end(&mut text).map_err(io)?;
            (text, None)
        };
        let doc = document::parse_json(&json, path, glb)?;
        document::check_required_extensions(&doc, path)?;
        if decompress_used(&json) {
            return Ok(Err(
                "its geometry is compressed (meshopt or Draco), which is decoded in memory".into(),
            ));
        }
        Ok(Ok(GltfStream {
            path: path.to_path_buf(),
            options: *options,
            glb,
            value: document::parse_document(&json),
            doc,
            bin,
            block: None,
        }))
    }

    /// Reads `block` bytes at a time instead of 1 MiB (so that tests cross block boundaries
    /// in small files).
    #[cfg(test)]
    pub(crate) fn with_block(mut self, block: u64) -> Self {
        self.block = Some(block);
        self
    }

    /// The container, as a load's [`crate::mesh::LoadInfo::format`] names it.
    pub(crate) fn format(&self) -> &'static str {
        if self.glb {
            "glb"
        } else {
            "gltf"
        }
    }

    /// Reads the default scene's triangle primitives into `sink`, as a load appends them to
    /// its mesh: each primitive's vertices (unless the sink does not want them, see
    /// [`Sink::wants`]) and then its triangles (always read: their checks are the load's).
    pub(crate) fn read(&self, sink: &mut impl Sink) -> Result<(), LoadError> {
        let path = self.path.as_path();
        let mut buffers =
            super::buffers::Buffers::in_files(path, &self.doc.buffers, self.bin.clone());
        if let Some(block) = self.block {
            buffers.block = block;
        }
        let mut geometry =
            scene::Geometry::new(path, &self.options, &self.doc, buffers, &self.value)
                .without_uvs();
        for (node, mesh_index, world) in scene::instances(&self.doc, path)? {
            geometry.append_mesh(sink, node, mesh_index, &world)?;
        }
        Ok(())
    }
}
