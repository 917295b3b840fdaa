//! What loading and orienting a mesh has to tell its user, as typed values with one wording
//! for every front end: the CLI prints them on stderr (`obscura: note:` / `obscura:
//! warning:`), the Python package returns them as its warnings. A front end only spells the
//! options a message names in its own way ([`Spelling`]), so a fix to a message reaches
//! every front end.

pub use super::orientation::Oriented;
use super::orientation::{self, Policy};
use super::{LoadInfo, Mesh};
use std::fmt::Write as _;

/// How serious a [`Notice`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// What was done for the user (a flip, a decoding): the values are as they should be.
    Note,
    /// What the user should act on: the values may not be what they want.
    Warning,
}

/// One thing loading or orienting a mesh did or found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Notice {
    /// [`Policy::Auto`] flipped a closed mesh wound inside-out.
    Flipped,
    /// A closed mesh wound inside-out is baked as it is ([`Policy::Warn`]): its AO comes from
    /// inside.
    InsideOut,
    /// Compressed geometry was decoded (the extensions, as [`LoadInfo::decoded_compression`]).
    Decoded(String),
    /// Triangles with a repeated vertex index were dropped.
    DroppedDegenerate(usize),
    /// Coincident STL corners were welded into shared vertices.
    Welded(usize),
}

/// How a front end writes the options a message names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Spelling {
    /// The orientation policy set to `auto`, `warn` and `keep`.
    pub orientation: [&'static str; 3],
    /// The explicit flip.
    pub flip_normals: &'static str,
    /// Options are keyword arguments (`rays`, `method="rays"`), not flags (`--rays`,
    /// `--method rays`).
    pub keywords: bool,
}

impl Spelling {
    /// The command line's: `--orientation auto`, `--flip-normals`.
    pub const CLI: Spelling = Spelling {
        orientation: [
            "--orientation auto",
            "--orientation warn",
            "--orientation keep",
        ],
        flip_normals: "--flip-normals",
        keywords: false,
    };
    /// The Python package's keyword arguments: `orientation="auto"`, `flip_normals=True`.
    pub const PYTHON: Spelling = Spelling {
        orientation: [
            "orientation=\"auto\"",
            "orientation=\"warn\"",
            "orientation=\"keep\"",
        ],
        flip_normals: "flip_normals=True",
        keywords: true,
    };

    /// The option `name` (the command line's flag without its dashes, e.g. `per-receiver`),
    /// with its `value` when given: `--per-receiver`, `--method rays`; as keywords
    /// `per_receiver`, `method="rays"`.
    pub fn option(&self, name: &str, value: Option<&str>) -> String {
        match (self.keywords, value) {
            (false, None) => format!("--{name}"),
            (false, Some(v)) => format!("--{name} {v}"),
            (true, None) => name.replace('-', "_"),
            (true, Some(v)) => format!("{}=\"{v}\"", name.replace('-', "_")),
        }
    }
}

impl Notice {
    pub fn level(&self) -> Level {
        match self {
            Notice::InsideOut | Notice::DroppedDegenerate(_) => Level::Warning,
            Notice::Flipped | Notice::Decoded(_) | Notice::Welded(_) => Level::Note,
        }
    }

    /// The message about the mesh read from `input`, with the options spelled as `spelling`
    /// says.
    pub fn message(&self, input: &str, spelling: &Spelling) -> String {
        let [auto, warn, keep] = spelling.orientation;
        let mut m = format!("{input}: ");
        // Writing into a String cannot fail.
        let _ = match self {
            Notice::Flipped => write!(
                m,
                "the mesh is closed and wound inside-out (volume < 0); flipped its normals \
                 ({auto}, the default; {warn} or {keep} bakes it as it is)"
            ),
            Notice::InsideOut => write!(
                m,
                "the mesh is closed and wound inside-out (volume < 0), so its AO is baked from \
                 inside; use {} or {auto}",
                spelling.flip_normals
            ),
            Notice::Decoded(what) => write!(
                m,
                "decoded {what}; a glTF output holds the geometry uncompressed, with the AO added"
            ),
            Notice::DroppedDegenerate(n) => {
                write!(
                    m,
                    "dropped {n} degenerate triangles (repeated vertex index)"
                )
            }
            Notice::Welded(n) => {
                write!(m, "welded {n} coincident STL corners into shared vertices")
            }
        };
        m
    }
}

/// What orienting a mesh found: [`Notice::Flipped`] or [`Notice::InsideOut`], if either.
pub fn of_orientation(oriented: &Oriented) -> Option<Notice> {
    if oriented.auto_flipped {
        Some(Notice::Flipped)
    } else if oriented.warn_inside_out {
        Some(Notice::InsideOut)
    } else {
        None
    }
}

/// What loading a mesh did, in the order the front ends say it.
pub fn of_load(info: &LoadInfo) -> Vec<Notice> {
    let mut out = Vec::new();
    if let Some(decoded) = &info.decoded_compression {
        out.push(Notice::Decoded(decoded.clone()));
    }
    if info.dropped_degenerate_triangles > 0 {
        out.push(Notice::DroppedDegenerate(info.dropped_degenerate_triangles));
    }
    if info.welded_vertices > 0 {
        out.push(Notice::Welded(info.welded_vertices));
    }
    out
}

/// Orients a loaded mesh for a bake ([`orientation::orient`] with `flip_normals` and
/// `policy`) and returns what orienting and loading it has to tell the user: the preparation
/// every front end makes before a bake.
pub fn orient(mesh: &mut Mesh, flip_normals: bool, policy: Policy) -> (Oriented, Vec<Notice>) {
    let oriented = orientation::orient(mesh, flip_normals, policy);
    let mut notices: Vec<Notice> = of_orientation(&oriented).into_iter().collect();
    notices.extend(of_load(&mesh.info));
    (oriented, notices)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_inside_out_closed_mesh_is_flipped_or_reported_as_the_policy_says() {
        let inward = || crate::testing::uv_sphere(1.0, 8, 16, true);
        let (o, n) = orient(&mut inward(), false, Policy::Auto);
        assert!(o.auto_flipped);
        assert_eq!(n, vec![Notice::Flipped]);
        let (_, n) = orient(&mut inward(), false, Policy::Warn);
        assert_eq!(n, vec![Notice::InsideOut]);
        assert_eq!(n[0].level(), Level::Warning);
        let (_, n) = orient(&mut inward(), false, Policy::Keep);
        assert!(n.is_empty());
        let (_, n) = orient(&mut inward(), true, Policy::Warn);
        assert!(n.is_empty(), "explicitly flipped: outward");
    }

    #[test]
    fn messages_name_the_options_in_the_front_ends_spelling() {
        let cli = Notice::InsideOut.message("a.obj", &Spelling::CLI);
        assert_eq!(
            cli,
            "a.obj: the mesh is closed and wound inside-out (volume < 0), so its AO is baked \
             from inside; use --flip-normals or --orientation auto"
        );
        let py = Notice::InsideOut.message("arrays", &Spelling::PYTHON);
        assert!(
            py.ends_with("use flip_normals=True or orientation=\"auto\""),
            "{py}"
        );
        // The same words but for the options' spelling.
        let strip = |s: &str, sp: &Spelling| {
            let mut s = s.replacen(sp.flip_normals, "FLIP", 1);
            for (k, o) in sp.orientation.iter().enumerate() {
                s = s.replace(o, &format!("ORIENT{k}"));
            }
            s
        };
        for notice in [Notice::Flipped, Notice::InsideOut] {
            assert_eq!(
                strip(&notice.message("x", &Spelling::CLI), &Spelling::CLI),
                strip(&notice.message("x", &Spelling::PYTHON), &Spelling::PYTHON)
            );
        }
    }

    #[test]
    fn load_notices_follow_the_load_info() {
        let info = LoadInfo {
            dropped_degenerate_triangles: 2,
            welded_vertices: 5,
            decoded_compression: Some("KHR_draco_mesh_compression".into()),
            ..LoadInfo::default()
        };
        assert_eq!(
            of_load(&info),
            vec![
                Notice::Decoded("KHR_draco_mesh_compression".into()),
                Notice::DroppedDegenerate(2),
                Notice::Welded(5)
            ]
        );
        assert!(of_load(&LoadInfo::default()).is_empty());
    }
}
