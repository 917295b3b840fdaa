//! `obscura demo` (the README's first command) and `obscura render`.

use crate::bake::thread_pool;
use crate::cli::{DemoArgs, RenderArgs};
use crate::progress::Bar;
use crate::Failure;
use obscura::bake::{self, BakeOptions, Preset, Range};
use obscura::mesh::{self, LoadOptions};
use obscura::render::{self as draw, Camera, RenderOptions, Shading};
use std::time::Instant;

pub fn run(args: DemoArgs) -> Result<(), Failure> {
    let t = Instant::now();
    let pool = thread_pool(args.threads)?;
    std::fs::create_dir_all(&args.output)
        .map_err(|e| Failure::runtime(format!("{}: cannot create: {e}", args.output.display())))?;
    let scene = obscura::demo::demo_scene();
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
                camera: Some(obscura::demo::demo_camera()),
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
    let m = mesh::load(&args.input, &LoadOptions::default())
        .map_err(|e| Failure::input(e.to_string()))?;
    let shading = match args.shading.as_str() {
        "diffuse" => Shading::Diffuse,
        "ao-diffuse" => Shading::AoTimesDiffuse,
        _ => Shading::Ao,
    };
    let texture = match &args.texture {
        Some(p) => Some(
            obscura::texture::Texture::read_png(p).map_err(|e| Failure::input(e.to_string()))?,
        ),
        None => None,
    };
    let uv_triangles = match &texture {
        Some(_) => Some(obscura::mesh::uv::uv_triangles(&m).ok_or_else(|| {
            Failure::input(format!(
                "{}: --texture needs texture coordinates (OBJ vt / glTF TEXCOORD_0)",
                args.input.display()
            ))
        })?),
        None => None,
    };
    let values = match &args.ao {
        _ if texture.is_some() => None,
        Some(p) => {
            Some(obscura::output::read_values(p).map_err(|e| Failure::input(e.to_string()))?)
        }
        None if shading != Shading::Diffuse => {
            Some(obscura::output::read_values(&args.input).map_err(|_| {
                Failure::input(format!(
                    "{}: has no per-vertex AO; pass --ao FILE or --shading diffuse",
                    args.input.display()
                ))
            })?)
        }
        None => None,
    };
    if let Some(v) = &values {
        if v.len() != m.positions.len() {
            return Err(Failure::input(format!(
                "AO has {} values but the mesh has {} vertices",
                v.len(),
                m.positions.len()
            )));
        }
    }
    let aspect = args.width as f64 / args.height as f64;
    let camera = if args.up == "z" {
        Camera::default_fit_z_up(&m.positions, aspect)
    } else {
        Camera::default_fit(&m.positions, aspect)
    };
    let options = RenderOptions {
        shading,
        width: args.width,
        height: args.height,
        camera: Some(camera),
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
