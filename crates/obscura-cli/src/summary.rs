//! The lines `obscura bake` prints on stderr when it is done: what was baked, by which
//! method with its work in machine-independent counts, and what was written.

use crate::cli::BakeArgs;
use obscura::bake::transfer;
use obscura::report::Report;
use std::path::Path;

/// The summary lines on stderr.
pub(crate) fn summarize(
    args: &BakeArgs,
    report: &Report,
    textures: &[(&obscura::texture::TextureBake, &Path)],
) {
    eprintln!(
        "obscura: {} — {} vertices, {} elements, {} {} (range {}), {}, mean AO {:.4}, \
         solve {:.3} s, total {:.3} s",
        args.input.display(),
        report.vertices,
        report.elements,
        report.method,
        report.range_spec,
        report
            .range
            .map_or("none".to_string(), |r| format!("{r:.6}")),
        report.work_summary(),
        report.mean_accessibility,
        report.seconds.solve,
        report.seconds.total,
    );
    if let Some(a) = &report.atlas {
        eprintln!(
            "obscura: atlas: {} charts covering {:.1} % of the texture, {} texels per unit, {} \
             texels of padding, {} vertices with one UV each (glTF/PLY; the input has {}), \
             {:.3} s",
            a.charts,
            100.0 * a.utilization,
            a.texels_per_unit,
            a.padding,
            a.uv_vertices,
            report.vertices,
            a.seconds
        );
    }
    if let Some(t) = &report.transfer {
        let line = |what: &str, c: &transfer::TransferCounts| {
            eprintln!(
                "obscura: transfer from {} ({what}, cage {:.6}): {} samples: {} on HIGH's \
                 vertices, {} hits, {} misses took the closest point",
                t.high, t.cage, c.samples, c.on_high_vertices, c.hits, c.fallbacks
            )
        };
        line("vertices", &t.vertices);
        if let Some(c) = &t.texels {
            line("texels", c);
        }
    }
    if let Some(f) = &report.vertex_fit {
        eprintln!(
            "obscura: least-squares fit: {} surface samples ({:.0} per unit area / L²), {} \
             vertex values, {} CG iterations, relative residual {:.1e}{}, fit {:.3} s",
            f.samples,
            f.samples_per_area,
            f.unknowns,
            f.cg_iterations,
            f.cg_relative_residual,
            if f.cg_converged {
                ""
            } else {
                " (not converged)"
            },
            f.fit_seconds,
        );
    }
    for (bake, path) in textures {
        let c = &bake.counts;
        let baked = c.texels_inside + c.texels_edge;
        // Coarse to fine: how many were traced (--texel-step).
        let traced = match c.texels_interpolated {
            0 => String::new(),
            n => format!(", {} traced and {n} interpolated", baked - n),
        };
        eprintln!(
            "obscura: texture {} ({}×{}): {baked} texels baked ({} on island borders{traced}), \
             {} dilated, solve {:.3} s",
            path.display(),
            bake.texture().width(),
            bake.texture().height(),
            c.texels_edge,
            c.texels_dilated,
            bake.stats.solve_seconds,
        );
    }
    eprintln!("obscura: wrote {}", report.written.join(", "));
}
