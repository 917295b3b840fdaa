//! The paper's figures for one mesh (diffuse, AO at both ranges, AO × diffuse) and error heat
//! maps against the reference, as PNGs.

use crate::failure::Failure;
use obscura::mesh::Mesh;
use std::path::Path;

/// Writes the paper's figures for `m` into `dir` (`<name>-<figure>.png`), plus error maps
/// against `reference` where it has the mesh; returns the file names written.
#[allow(clippy::too_many_arguments)]
pub fn write(
    dir: &Path,
    name: &str,
    m: &Mesh,
    ao_inf: &[f32],
    ao_r12: &[f32],
    reference: &Path,
    up_z: bool,
    (w, h): (u32, u32),
) -> Result<Vec<String>, Failure> {
    use obscura::render::{render, Camera, Colormap, RenderOptions, Shading};
    let aspect = w as f64 / h as f64;
    let camera = if up_z {
        Camera::default_fit_z_up(&m.positions, aspect)
    } else {
        Camera::default_fit(&m.positions, aspect)
    };
    let draw = |values: Option<&[f32]>, shading: Shading| {
        render(
            m,
            values,
            &RenderOptions {
                shading,
                width: w,
                height: h,
                camera: Some(camera),
                ..RenderOptions::default()
            },
        )
    };
    let mut made = Vec::new();
    let mut save = |file: String, image: obscura::render::Image| -> Result<(), Failure> {
        let path = dir.join(&file);
        image
            .write_png(&path)
            .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", path.display())))?;
        made.push(file);
        Ok(())
    };
    save(format!("{name}-diffuse.png"), draw(None, Shading::Diffuse))?;
    let mut img = draw(Some(ao_inf), Shading::Ao);
    img.draw_label(&format!("{name} AO, no range limit"));
    save(format!("{name}-ao-inf.png"), img)?;
    let mut img = draw(Some(ao_r12), Shading::Ao);
    img.draw_label(&format!("{name} AO, range L/12"));
    save(format!("{name}-ao-L12.png"), img)?;
    save(
        format!("{name}-ao-diffuse.png"),
        draw(Some(ao_r12), Shading::AoTimesDiffuse),
    )?;
    for (tag, ours) in [("inf", ao_inf), ("r12", ao_r12)] {
        let path = reference.join(format!("{name}.{tag}.f32"));
        let Ok(truth) = obscura::output::read_raw(&path) else {
            eprintln!(
                "obscura paper: note: no reference {}; skipping its error map",
                path.display()
            );
            continue;
        };
        if truth.len() != ours.len() {
            continue;
        }
        let c = obscura::bake::compare::compare(&truth, ours)
            .map_err(|e| Failure::input(e.to_string()))?;
        // reference − ours: negative (blue) where we are too open, positive (red) where too dark.
        let diff: Vec<f32> = truth.iter().zip(ours).map(|(t, o)| t - o).collect();
        // Scale to the 99th percentile so a few outliers do not wash the map out.
        let cmap = Colormap::Diverging {
            limit: (c.p99_abs_error as f32).max(0.01),
        };
        let mut img = draw(Some(&diff), Shading::Scalar { colormap: cmap });
        img.draw_color_bar(&cmap);
        img.draw_label(&format!("{name} {tag}: RMSE {:.4}", c.rmse));
        save(format!("{name}-error-{tag}.png"), img)?;
    }
    Ok(made)
}
