//! What makes two partial results joinable: the input's hash, the bake options and the front
//! end's context (e.g. its orientation flags), recorded in every part and chunk file.
//!
//! Options travel as [`OptionsRecord`], a serde mirror of [`BakeOptions`] whose floats are
//! written as their bit patterns, so that a part decodes to exactly the options it was baked
//! with (JSON numbers would round-trip through decimal text).

use crate::bake::{
    BakeOptions, DiskKnobs, Kernel, Method, MethodOptions, Range, Sampler, TracerOptions,
};
use crate::solver::disk_knobs;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::Path;

/// The hash of an input, as lowercase hex SHA-256 of its bytes.
pub fn hash_file(path: &Path) -> std::io::Result<String> {
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hex(&hasher.finalize()))
}

/// The same hash of bytes in memory (or of a name, for generated inputs).
pub fn hash_bytes(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Who a partial result belongs to: the input and the front end's context. Parts and chunks
/// join only when these, the options and the tile count are equal.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Identity {
    /// [`hash_file`] of the input.
    pub input_hash: String,
    /// Whatever else decided the mesh that was baked, in the front end's words (the CLI puts
    /// its orientation flags here); compared as text.
    pub context: String,
}

impl Identity {
    /// The identity of a bake of the file at `path` oriented with [`crate::mesh::orientation::orient`]
    /// and these flags: the file's hash and [`context`]. Every front end (the CLI, the Python
    /// package) that uses it makes parts that join each other's.
    pub fn of_file(
        path: &Path,
        flip_normals: bool,
        policy: crate::mesh::orientation::Policy,
    ) -> std::io::Result<Identity> {
        Ok(Identity {
            input_hash: hash_file(path)?,
            context: context(flip_normals, policy),
        })
    }
}

/// The context of a mesh oriented with [`crate::mesh::orientation::orient`] and these flags.
pub fn context(flip_normals: bool, policy: crate::mesh::orientation::Policy) -> String {
    format!("flip-normals={flip_normals} orientation={policy:?}")
}

/// The flags a [`context`] was made of (`None` for another front end's context): what a
/// merge needs to orient the mesh it writes as the tiles' bakes oriented it.
pub fn parse_context(context: &str) -> Option<(bool, crate::mesh::orientation::Policy)> {
    use crate::mesh::orientation::Policy;
    [false, true]
        .into_iter()
        .flat_map(|f| [Policy::Warn, Policy::Auto, Policy::Keep].map(|p| (f, p)))
        .find(|&(f, p)| self::context(f, p) == context)
}

disk_knobs! {
    /// [`BakeOptions`] as written to part and chunk files: its fields in its order, the
    /// floats as their bits.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct OptionsRecord {
        pub method: Method,
        /// `inf`, `relative` or `absolute`, with `range_bits` the f64's bits.
        pub range: String,
        pub range_bits: u64,
    } {
        pub theta_bits: u32,
        pub rays: u32,
        pub sampler: Sampler,
        /// The tolerance's bits; absent without one (and in files written before it existed).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub tolerance_bits: Option<u64>,
        pub splat_bits: u32,
        pub kernel: Kernel,
    }
}

impl OptionsRecord {
    pub fn of(o: &BakeOptions) -> OptionsRecord {
        let (range, range_bits) = match o.range {
            Range::Infinite => ("inf", 0),
            Range::Relative(f) => ("relative", f.to_bits()),
            Range::Absolute(d) => ("absolute", d.to_bits()),
        };
        let k = o.knobs();
        disk_knobs!(OptionsRecord {
            method: o.kind(),
            range: range.to_string(),
            range_bits,
            theta_bits: o.theta().to_bits(),
            rays: o.tracer.rays,
            sampler: o.tracer.sampler,
            tolerance_bits: o.tracer.tolerance.map(f64::to_bits),
            splat_bits: o.splat().to_bits(),
            kernel: k.kernel,
        } knobs of k)
    }

    /// The options back (the fields the method does not have are not read); an error names a
    /// range kind that is not one of ours. Every field of [`BakeOptions`] is named here (a
    /// literal), so a field added to it fails to compile until it is recorded.
    pub fn options(&self) -> Result<BakeOptions, String> {
        let range = match self.range.as_str() {
            "inf" => Range::Infinite,
            "relative" => Range::Relative(f64::from_bits(self.range_bits)),
            "absolute" => Range::Absolute(f64::from_bits(self.range_bits)),
            other => return Err(format!("unknown range kind {other:?}")),
        };
        let disk = disk_knobs!(DiskKnobs { kernel: self.kernel, } knobs of self);
        let method = match self.method {
            Method::Octree => MethodOptions::Octree(disk),
            Method::Brute => MethodOptions::Brute(disk),
            Method::Hierarchy => MethodOptions::Hierarchy {
                disk,
                theta: f32::from_bits(self.theta_bits),
            },
            Method::Rays => MethodOptions::Rays,
            Method::PointBased => MethodOptions::PointBased {
                splat: f32::from_bits(self.splat_bits),
            },
        };
        Ok(BakeOptions {
            range,
            method,
            tracer: TracerOptions {
                rays: self.rays,
                sampler: self.sampler,
                tolerance: self.tolerance_bits.map(f64::from_bits),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::Preset;

    #[test]
    fn options_round_trip_exactly_through_json() {
        for preset in [
            Preset::Fast,
            Preset::Paper,
            Preset::Balanced,
            Preset::Accurate,
        ] {
            for range in [Range::Infinite, Range::PAPER, Range::Absolute(0.1 + 0.2)] {
                let o = BakeOptions::from_preset(preset, range);
                let hierarchy = o.with_method(Method::Hierarchy).with_theta(0.1 + 0.2);
                let splat = o.with_method(Method::PointBased).with_splat(0.1 + 0.2);
                for o in [o, hierarchy, splat] {
                    let json = serde_json::to_string(&OptionsRecord::of(&o)).unwrap();
                    let back: OptionsRecord = serde_json::from_str(&json).unwrap();
                    assert_eq!(back.options().unwrap(), o);
                }
            }
        }
    }

    #[test]
    fn contexts_parse_back_to_their_flags() {
        use crate::mesh::orientation::Policy;
        for f in [false, true] {
            for p in [Policy::Warn, Policy::Auto, Policy::Keep] {
                assert_eq!(parse_context(&context(f, p)), Some((f, p)));
            }
        }
        assert_eq!(parse_context(""), None);
    }

    #[test]
    fn hashes_are_sha256() {
        // The SHA-256 of "abc" (FIPS 180-2, appendix B.1).
        assert_eq!(
            hash_bytes(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
