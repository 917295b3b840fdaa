//! What a bake says besides its result: typed, so that every front end words it the same way,
//! with the options spelled as it takes them ([`Spelling`]: `--rays` on the command line,
//! `rays=` in Python).

use crate::bake::Method;
pub use crate::mesh::notice::{Level, Notice, Spelling};

/// Which options an ignored option applies to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AppliesTo {
    /// The ray tracer: `--method rays` and the (ray-traced) thickness.
    RaysAndThickness,
    PointBased,
    Hierarchy,
    /// The disk methods, for options of their passes or emitters.
    DiskMethods,
    /// The disk methods' passes: rays and point-based see visibility directly.
    DiskPasses,
    /// The octree methods' receiver grouping.
    OctreeMethods,
}

/// One thing a bake says: about the input mesh, or about options that do not do what they
/// might seem to.
#[derive(Clone, Debug, PartialEq)]
pub enum Warning {
    /// About the mesh read from `input` (winding, dropped triangles, decoding, welding).
    Mesh { input: String, notice: Notice },
    /// `option` (named as the command line's flag, without dashes) was given, and `method`
    /// does not use it.
    Ignored {
        option: &'static str,
        method: Method,
        applies_to: AppliesTo,
    },
    /// Thickness is ray traced (`rays` per vertex) although the AO uses `method`.
    ThicknessRayTraced { method: Method, rays: u32 },
    /// Bent normals of a disk method follow Bunnell's approximation.
    BentNormalsOfDisks { method: Method },
    /// Rays per receiver were given with a tolerance, which decides them.
    RaysWithTolerance,
    /// The UVs of `instances` primitive instances of a kept glTF scene share texels with other
    /// surfaces, so they get a new atlas.
    OverlapLaidOut { input: String, instances: usize },
    /// What a map's bake said (`map`: its name in messages, empty for the one map).
    Map {
        input: String,
        map: String,
        warning: crate::texture::TextureWarning,
    },
    /// `corners` triangle corners have UVs outside [0, 1] under a clamped sampler.
    CornersOutsideClamped {
        input: String,
        map: String,
        corners: usize,
    },
}

impl Warning {
    /// A note (for information) or a warning (something may be wrong).
    pub fn level(&self) -> Level {
        match self {
            Warning::Mesh { notice, .. } => notice.level(),
            Warning::Map { .. } => Level::Warning,
            _ => Level::Note,
        }
    }

    /// The message, with the options spelled as `spelling` says.
    pub fn message(&self, spelling: &Spelling) -> String {
        let method = |m: &Method| spelling.option("method", Some(m.name()));
        match self {
            Warning::Mesh { input, notice } => notice.message(input, spelling),
            Warning::Ignored {
                option,
                method: m,
                applies_to,
            } => {
                let option = match *option {
                    "group" => format!(
                        "{}/{}",
                        spelling.option("group", None),
                        spelling.option("per-receiver", None)
                    ),
                    o => spelling.option(o, None),
                };
                let who = match applies_to {
                    AppliesTo::RaysAndThickness => {
                        format!("rays and {}", spelling.option("thickness", None))
                    }
                    AppliesTo::PointBased => "point-based".into(),
                    AppliesTo::Hierarchy => "hierarchy".into(),
                    AppliesTo::DiskMethods => "the disk methods".into(),
                    AppliesTo::DiskPasses => {
                        "the disk methods: rays and point-based see visibility directly".into()
                    }
                    AppliesTo::OctreeMethods => "the octree methods".into(),
                };
                format!(
                    "{option} has no effect with {} (it applies to {who})",
                    method(m)
                )
            }
            Warning::ThicknessRayTraced { method: m, rays } => format!(
                "{} is ray traced ({rays} rays per vertex) although the AO uses {}",
                spelling.option("thickness", None),
                method(m)
            ),
            Warning::BentNormalsOfDisks { method: m } => format!(
                "{} with {} follow Bunnell's disk approximation (n − Σ form factor × \
                 direction); {} or point-based average the unoccluded directions",
                spelling.option("bent-normals", None),
                method(m),
                spelling.option("method", Some("rays")),
            ),
            Warning::OverlapLaidOut { input, instances } => format!(
                "{input}: the UVs of {instances} primitive instances share texels with other \
                 surfaces (tiled, reused or mirrored shells, or one mesh placed by several \
                 nodes), so one map could hold only a mean there; they get a new UV atlas, each \
                 surface its own AO ({} keeps their UVs)",
                spelling.option("overlap", Some("mean"))
            ),
            Warning::Map {
                input,
                map,
                warning,
            } => format!("{input}{map}: {warning}"),
            Warning::CornersOutsideClamped {
                input,
                map,
                corners,
            } => format!(
                "{input}{map}: {corners} triangle corners have texture coordinates outside \
                 [0, 1]; the parts of the layout outside the texture are not baked (its edge \
                 texels stand in there; {} bakes a tiled layout of an OBJ, PLY or STL input)",
                spelling.option("wrap", Some("repeat"))
            ),
            Warning::RaysWithTolerance => format!(
                "{} has no effect with {} (rays come in rounds of 32, up to 4096)",
                spelling.option("rays", None),
                spelling.option("tolerance", None)
            ),
        }
    }

    /// `obscura: note: …` / `obscura: warning: …`, as the command line prints it.
    pub fn cli_line(&self) -> String {
        let level = match self.level() {
            Level::Note => "note",
            Level::Warning => "warning",
        };
        format!("obscura: {level}: {}", self.message(&Spelling::CLI))
    }
}
