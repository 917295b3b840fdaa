//! `obscura demo` (the README's first command) and `obscura render`.

use crate::bake::{output_failure, thread_pool};
use crate::cli::{DemoArgs, RenderArgs};
use crate::failure::Failure;
use crate::progress::Bar;
use obscura::bake::{self, BakeOptions, Preset, Range};
use obscura::mesh::{self, LoadOptions};
use obscura::render::view::{self, UpAxis, ViewName};
use obscura::render::{self as draw, RenderOptions, Shading};
use std::time::Instant;

pub fn run(args: DemoArgs) -> Result<(), Failure> {
    let t = Instant::now();
    let pool = thread_pool(args.threads)?;
    std::fs::create_dir_all(&args.output)
        .map_err(|e| Failure::runtime(format!("{}: cannot create: {e}", args.output.display())))?;
    let scene = obscura::render::demo::demo_scene();
    // The default bake (what `obscura bake` does without method flags), at L/12.
    let options = BakeOptions::from_preset(Preset::default(), Range::PAPER);
    let bar = Bar::new("demo", args.quiet);
    let result = pool
        .install(|| bake::bake_with_progress(&scene, &options, &|d, n| bar.update(d, n)))
        .map_err(|e| Failure::runtime(format!("demo scene: {e}")))?;
    bar.finish();
    let ao = &result.accessibility;
    let ply = args.output.join("demo.ply");
    obscura::output::write_mesh_file(&ply, &scene, ao)
        .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", ply.display())))?;
    let (w, h) = (args.width, args.width * 3 / 4);
    let image = pool.install(|| {
        draw::render(
            &scene,
            Some(ao),
            &RenderOptions {
                shading: Shading::Ao,
                width: w,
                height: h,
                camera: Some(obscura::render::demo::demo_camera()),
                ..RenderOptions::default()
            },
        )
    });
    let png = args.output.join("demo.png");
    image
        .write_png(&png)
        .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", png.display())))?;
    if !args.quiet {
        eprintln!(
            "obscura demo: baked {} vertices ({} rays, default preset: rays with visibility, L/12) in {:.2} s; wrote {} and {} ({}×{}) in {:.2} s total",
            scene.positions.len(),
            result.stats.rays.map_or(0, |r| r.rays_traced),
            result.stats.solve_seconds,
            png.display(),
            ply.display(),
            w,
            h,
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

pub fn render(args: RenderArgs) -> Result<(), Failure> {
    // The output first: a wrong extension or folder is refused before any work.
    if !crate::failure::has_extension(&args.output, "png") {
        return Err(Failure::input(format!(
            "{}: render writes PNG only; give the output the extension .png",
            args.output.display()
        )));
    }
    obscura::output::check_destination(&args.output).map_err(output_failure)?;
    let m = mesh::load(&args.input, &LoadOptions::default())
        .map_err(|e| Failure::input(e.to_string()))?;
    let shading = match args.shading.as_str() {
        "diffuse" => Shading::Diffuse,
        "ao-diffuse" => Shading::AoTimesDiffuse,
        _ => Shading::Ao,
    };
    let texture = read_texture(&args)?;
    let uv_triangles = match &texture {
        Some(_) => Some(obscura::mesh::uv::uv_triangles(&m).ok_or_else(|| {
            Failure::input(format!(
                "{}: --texture needs texture coordinates (OBJ vt / glTF TEXCOORD_0)",
                args.input.display()
            ))
        })?),
        None => None,
    };
    let values = match &texture {
        Some(_) => None,
        None => vertex_values(&args, &m, shading)?,
    };
    let options = RenderOptions {
        shading,
        width: args.width,
        height: args.height,
        camera: Some(camera(&args, &m)?),
        ..RenderOptions::default()
    };
    let image = match (&texture, &uv_triangles) {
        (Some(texture), Some(triangles)) => draw::render_textured(&m, texture, triangles, &options),
        _ => draw::render(&m, values.as_deref(), &options),
    };
    image
        .write_png(&args.output)
        .map_err(|e| Failure::runtime(format!("{}: cannot write: {e}", args.output.display())))
}

/// `--gamma` applied to an AO value.
fn contrast(args: &RenderArgs, v: f32) -> f32 {
    if args.gamma == 1.0 {
        v
    } else {
        v.powf(args.gamma)
    }
}

/// `--texture`: the AO texture to draw, read and given `--gamma`.
fn read_texture(args: &RenderArgs) -> Result<Option<obscura::texture::Texture>, Failure> {
    let Some(p) = &args.texture else {
        return Ok(None);
    };
    let t = obscura::texture::Texture::read_png(p).map_err(|e| Failure::input(e.to_string()))?;
    let values = t.values().iter().map(|&v| contrast(args, v)).collect();
    Ok(Some(
        obscura::texture::Texture::from_values(t.width(), t.height(), values)
            .ok_or_else(|| Failure::runtime("texture size changed"))?,
    ))
}

/// The per-vertex AO to draw, given `--gamma`: from `--ao FILE`, else from INPUT itself
/// (none for diffuse shading); refused when its count is not the mesh `m`'s.
fn vertex_values(
    args: &RenderArgs,
    m: &obscura::mesh::Mesh,
    shading: Shading,
) -> Result<Option<Vec<f32>>, Failure> {
    // The AO and the file it came from.
    let (v, from) = match &args.ao {
        Some(p) => (
            obscura::output::read_values(p).map_err(|e| Failure::input(e.to_string()))?,
            p.as_path(),
        ),
        None if shading != Shading::Diffuse => (
            obscura::output::read_values(&args.input).map_err(|_| {
                Failure::input(format!(
                    "{}: has no per-vertex AO; pass --ao FILE or --shading diffuse",
                    args.input.display()
                ))
            })?,
            args.input.as_path(),
        ),
        None => return Ok(None),
    };
    if v.len() != m.positions.len() {
        return Err(Failure::input(format!(
            "{}: has {} AO values but the mesh {} has {} vertices (was it baked from \
             another mesh?)",
            from.display(),
            v.len(),
            args.input.display(),
            m.positions.len()
        )));
    }
    Ok(Some(v.into_iter().map(|v| contrast(args, v)).collect()))
}

/// The camera around the mesh `m`: `--up` (or the axis found, said on stderr), the named
/// `--view`, and `--azimuth` / `--elevation` over it.
fn camera(args: &RenderArgs, m: &obscura::mesh::Mesh) -> Result<draw::Camera, Failure> {
    let (up, why) = match args.up.as_str() {
        "y" => (UpAxis::Y, "--up"),
        "z" => (UpAxis::Z, "--up"),
        _ => view::up_axis(m),
    };
    if args.up == "auto" {
        eprintln!(
            "obscura: note: {}: drawn {}-up ({why}; --up y or --up z to change)",
            args.input.display(),
            up.name()
        );
    }
    let named: ViewName = args.view.parse().map_err(Failure::input)?;
    let (azimuth, elevation) = named.angles();
    let aspect = args.width as f64 / args.height as f64;
    Ok(view::camera_around(
        &m.positions,
        up,
        args.azimuth.unwrap_or(azimuth),
        args.elevation.unwrap_or(elevation),
        aspect,
    ))
}
