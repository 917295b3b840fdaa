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
}

impl Warning {
    /// A note (for information) or a warning (something may be wrong).
    pub fn level(&self) -> Level {
        match self {
            Warning::Mesh { notice, .. } => notice.level(),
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
