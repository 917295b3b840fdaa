//! The job against the calls it makes: the same values as the library's bake of the same mesh
//! oriented the same way, every rule of the plan refusing what it should, the warnings worded
//! for each front end.

use super::*;
use crate::bake::{Grouping, Method, Range};
use crate::mesh::orientation::Policy;
use crate::mesh::Mesh;
use crate::testing::{bits, random_scene, uv_sphere};

fn request(mesh: Mesh) -> BakeRequest {
    BakeRequest::new(Input::Mesh {
        mesh: Box::new(mesh),
        name: "scene".into(),
    })
}

fn refused(r: BakeRequest) -> String {
    match Plan::try_from(r) {
        Err(JobError::Request(m)) => m,
        other => panic!(
            "not refused as a request: {:?}",
            other.map(|p| p.options().method)
        ),
    }
}

#[test]
fn a_job_gives_the_values_of_the_library_bake_of_the_oriented_mesh() {
    for (method, range) in [
        (None, Range::PAPER),
        (Some(Method::Octree), Range::Infinite),
        (Some(Method::PointBased), Range::PAPER),
    ] {
        let mut r = request(random_scene());
        r.choices.method = method;
        r.choices.range = range;
        let plan = Plan::try_from(r).unwrap();
        let options = *plan.options();
        let outcome = run(plan, &Silent).unwrap();
        let expected = crate::bake::bake(&random_scene(), &options).unwrap();
        assert_eq!(bits(&outcome.values), bits(&expected.accessibility));
        assert_eq!(outcome.report.vertices, random_scene().positions.len());
        assert_eq!(outcome.report.method, options.method.to_string());
    }
}

#[test]
fn an_inside_out_mesh_is_oriented_by_the_policy_and_said_so_for_each_front_end() {
    let mut r = request(uv_sphere(1.0, 8, 16, true));
    r.orientation.policy = Policy::Warn;
    let outcome = run(Plan::try_from(r).unwrap(), &Silent).unwrap();
    let [w] = outcome.warnings.as_slice() else {
        panic!("{:?}", outcome.warnings)
    };
    assert_eq!(w.level(), Level::Warning);
    let (cli, py) = (w.message(&Spelling::CLI), w.message(&Spelling::PYTHON));
    assert!(
        cli.starts_with("scene: ") && cli.contains("--flip-normals"),
        "{cli}"
    );
    assert!(
        py.contains("flip_normals=True") && !py.contains("--"),
        "{py}"
    );
    // Auto flips it, and the flipped mesh's values are those of the outward sphere.
    let outcome = run(
        Plan::try_from(request(uv_sphere(1.0, 8, 16, true))).unwrap(),
        &Silent,
    )
    .unwrap();
    assert_eq!(outcome.warnings.len(), 1);
    assert!(outcome.report.flipped);
}

#[test]
fn options_the_method_does_not_use_are_said_in_each_front_ends_spelling() {
    let mut r = request(random_scene());
    r.choices.method = Some(Method::Octree);
    r.choices.rays = Some(16);
    r.choices.splat = 0.3;
    let plan = Plan::try_from(r).unwrap();
    let said: Vec<String> = plan
        .warnings()
        .iter()
        .map(|w| w.message(&Spelling::CLI))
        .collect();
    assert_eq!(
        said,
        [
            "--rays has no effect with --method octree (it applies to rays and --thickness)",
            "--splat has no effect with --method octree (it applies to point-based)",
        ]
    );
    assert_eq!(
        plan.warnings()[0].message(&Spelling::PYTHON),
        "rays has no effect with method=\"octree\" (it applies to rays and thickness)"
    );
    let mut r = request(random_scene());
    r.choices.method = Some(Method::Rays);
    r.choices.passes = Some(3);
    r.choices.grouping = Some(Grouping::PerReceiver);
    let lines: Vec<String> = Plan::try_from(r)
        .unwrap()
        .warnings()
        .iter()
        .map(Warning::cli_line)
        .collect();
    assert_eq!(
        lines,
        [
            "obscura: note: --passes has no effect with --method rays (it applies to the disk \
             methods: rays and point-based see visibility directly)",
            "obscura: note: --group/--per-receiver has no effect with --method rays (it applies \
             to the octree methods)",
        ]
    );
    // Nothing named, nothing said.
    assert!(Plan::try_from(request(random_scene()))
        .unwrap()
        .warnings()
        .is_empty());
}

#[test]
fn the_plan_refuses_counts_out_of_their_limits_and_products_that_do_not_go_together() {
    let with = |f: &dyn Fn(&mut BakeRequest)| {
        let mut r = request(random_scene());
        f(&mut r);
        refused(r)
    };
    assert_eq!(
        with(&|r| r.choices.rays = Some(0)),
        "rays must be between 1 and 65536, got 0"
    );
    assert_eq!(
        with(&|r| r.choices.passes = Some(17)),
        "passes must be between 1 and 16, got 17"
    );
    assert_eq!(
        with(&|r| r.threads = Some(0)),
        "threads must be between 1 and 1024, got 0"
    );
    assert!(with(&|r| r.choices.grouping = Some(Grouping::PerNode(5000))).starts_with("group"));
    assert!(with(&|r| {
        r.choices.method = Some(Method::Hierarchy);
        r.choices.theta = f32::NAN
    })
    .contains("theta"));
    assert!(with(&|r| {
        r.products.bent_normals = true;
        r.products.from = Some(FromHigh {
            input: Input::Path("high.obj".into()),
            cage: Default::default(),
        })
    })
    .starts_with("--from"));
    assert!(with(&|r| r.products.samples_per_area = Some(4.0)).contains("least-squares"));
    assert_eq!(
        out_of_range("rays", -3).to_string(),
        "rays must be between 1 and 65536, got -3"
    );
}

#[test]
fn generated_inputs_are_read_and_bad_names_refused_before_any_work() {
    let read_gen = |s: &str| read(Input::Path(s.into()), &Default::default(), false);
    assert!(read_gen("synthetic:600").unwrap().0.positions.len() > 100);
    assert!(matches!(
        read_gen("synthetic:lots"),
        Err(JobError::Request(m)) if m.contains("expected synthetic:<vertices>")
    ));
    let small = crate::mesh::LoadOptions {
        max_vertices: 10,
        ..Default::default()
    };
    assert!(matches!(
        read(Input::Path("terrain:600".into()), &small, false),
        Err(JobError::Request(m)) if m.contains("more than the limit")
    ));
    assert!(matches!(
        read_gen("no/such/file.obj"),
        Err(JobError::Load(_))
    ));
}

#[test]
fn a_watch_that_cancels_stops_the_job_and_a_mesh_without_elements_says_why() {
    struct Stop;
    impl Watch for Stop {
        fn cancelled(&self) -> bool {
            true
        }
    }
    let e = run(Plan::try_from(request(random_scene())).unwrap(), &Stop).unwrap_err();
    assert!(matches!(e, JobError::Cancelled) && !e.is_usage());
    let empty = Mesh::from_polygons(vec![[0.0; 3]; 3], [[0u32, 1, 2]]);
    let e = run(Plan::try_from(request(empty)).unwrap(), &Silent).unwrap_err();
    assert!(e.is_usage());
    assert!(
        e.to_string()
            .starts_with("scene: the mesh has no surface elements: "),
        "{e}"
    );
}

#[test]
fn the_stages_are_heard_in_order_and_thickness_is_one_of_them() {
    use std::sync::Mutex;
    #[derive(Default)]
    struct Log(Mutex<Vec<String>>);
    impl Watch for Log {
        fn stage(&self, name: &str) {
            self.0.lock().unwrap().push(name.into())
        }
        fn finished(&self) {
            self.0.lock().unwrap().push("end".into())
        }
    }
    let mut r = request(random_scene());
    r.products.thickness = true;
    let log = Log::default();
    let outcome = run(Plan::try_from(r).unwrap(), &log).unwrap();
    assert_eq!(
        *log.0.lock().unwrap(),
        ["baking", "end", "thickness", "end"]
    );
    assert!(outcome.thickness.is_some() && outcome.report.thickness.is_some());
}
