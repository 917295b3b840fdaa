//! Reproducing Wassenius' results tables (figures five and six): for each mesh, the four
//! configurations — no range limit / limit L/12, each without and with the hemisphere test —
//! plus brute force with the same cutoff, so the table shows that the octree changes time and
//! not values.
//!
//! The paper's numbers (Pentium 4, 2.8 GHz, per-receiver traversal) are kept here as data so the
//! table can put them beside ours with the speed-up ratios of both.

use super::Steps;
use crate::measure::{measure_with, Measurement};
use obscura::bake::{BakeError, BakeOptions, Grouping, Method, Range};
use obscura::element::Elements;

/// One row of the paper's tables.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct PaperRow {
    pub scene: &'static str,
    pub elements: usize,
    pub limited_range: bool,
    pub hemisphere_test: bool,
    pub seconds: f64,
}

/// Figures five and six of the paper.
pub const PAPER_ROWS: [PaperRow; 8] = [
    PaperRow {
        scene: "teapot",
        elements: 19_200,
        limited_range: false,
        hemisphere_test: false,
        seconds: 531.21,
    },
    PaperRow {
        scene: "teapot",
        elements: 19_200,
        limited_range: false,
        hemisphere_test: true,
        seconds: 178.8,
    },
    PaperRow {
        scene: "teapot",
        elements: 19_200,
        limited_range: true,
        hemisphere_test: false,
        seconds: 8.328,
    },
    PaperRow {
        scene: "teapot",
        elements: 19_200,
        limited_range: true,
        hemisphere_test: true,
        seconds: 7.832,
    },
    PaperRow {
        scene: "head model",
        elements: 94_860,
        limited_range: false,
        hemisphere_test: false,
        seconds: 8521.0,
    },
    PaperRow {
        scene: "head model",
        elements: 94_860,
        limited_range: false,
        hemisphere_test: true,
        seconds: 4030.0,
    },
    PaperRow {
        scene: "head model",
        elements: 94_860,
        limited_range: true,
        hemisphere_test: false,
        seconds: 130.9,
    },
    PaperRow {
        scene: "head model",
        elements: 94_860,
        limited_range: true,
        hemisphere_test: true,
        seconds: 113.53,
    },
];

/// One of our rows, with the paper's row it reproduces.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TableRow {
    pub ours: Measurement,
    /// Our speed-up against our unaccelerated configuration (no range, no hemisphere test).
    pub speedup: f64,
    /// Max |octree − brute| at the same cutoff (the octree changes time, not values).
    pub max_abs_vs_brute: f32,
    pub brute_seconds: f64,
    pub paper: Option<PaperRow>,
    /// The paper's speed-up against its unaccelerated row.
    pub paper_speedup: Option<f64>,
}

/// Measures the four configurations (and brute force at each cutoff) on `elements`.
/// `paper_scene` names the paper's scene these rows compare with (`"teapot"`, `"head model"`).
/// Each of the six configurations reports its progress to a monitor from `steps`, made when
/// it starts and dropped when it ends.
pub fn reproduce(
    mesh: &str,
    elements: &Elements,
    paper_scene: Option<&str>,
    grouping: Grouping,
    runs: u32,
    steps: Steps<'_>,
) -> Result<Vec<TableRow>, BakeError> {
    let mut rows = Vec::new();
    let mut base_seconds = None;
    // Progress on stderr, one line per configuration: the head model takes minutes.
    let start = std::time::Instant::now();
    let mut step = 0;
    let mut say = |what: String| {
        step += 1;
        eprintln!(
            "obscura paper: {mesh}: [{step}/6] {what} ({:.0} s so far) …",
            start.elapsed().as_secs_f64()
        );
        steps(&format!("{step}/6"))
    };
    for (limited, range) in [(false, Range::Infinite), (true, Range::PAPER)] {
        let bar = say(format!("brute force, range {range}"));
        let brute = measure_with(
            mesh,
            elements,
            &BakeOptions {
                range,
                ..BakeOptions::of(Method::Brute)
            },
            1,
            &*bar,
        )?;
        drop(bar);
        for hemi in [false, true] {
            let o = BakeOptions {
                range,
                ..BakeOptions::of(Method::Octree)
            }
            .with_disk(|k| {
                k.hemisphere_test = hemi;
                k.grouping = grouping;
            });
            let bar = say(format!(
                "octree, range {range}, hemisphere test {}, {runs} run(s)",
                if hemi { "on" } else { "off" }
            ));
            let m = measure_with(mesh, elements, &o, runs, &*bar)?;
            drop(bar);
            let base = *base_seconds.get_or_insert(m.solve_seconds);
            let paper = paper_scene.and_then(|s| {
                PAPER_ROWS
                    .iter()
                    .find(|r| {
                        r.scene == s && r.limited_range == limited && r.hemisphere_test == hemi
                    })
                    .copied()
            });
            let paper_base = paper_scene
                .and_then(|s| PAPER_ROWS.iter().find(|r| r.scene == s))
                .map(|r| r.seconds);
            let diff = obscura::bake::compare::compare(&brute.accessibility, &m.accessibility)
                .map_or(f32::NAN, |c| c.max_abs_error as f32);
            rows.push(TableRow {
                speedup: base / m.solve_seconds.max(1e-12),
                max_abs_vs_brute: diff,
                brute_seconds: brute.solve_seconds,
                paper_speedup: paper.zip(paper_base).map(|(p, b)| b / p.seconds),
                paper,
                ours: m,
            });
        }
    }
    Ok(rows)
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[TableRow]) -> String {
    let mut s = String::from(
        "| mesh | elements (paper) | range | hemisphere test | solve s (paper s) | speed-up (paper) | pairs evaluated | nodes visited | culled range / hemisphere | brute s, same cutoff | max abs vs brute |\n\
         |---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let m = &r.ours;
        s += &format!(
            "| {} | {} ({}) | {} | {} | {:.4} ({}) | {:.1}x ({}) | {} | {} | {} / {} | {:.4} | {:.1e} |\n",
            m.mesh,
            m.elements,
            r.paper.map_or("–".into(), |p| p.elements.to_string()),
            if m.range == "inf" { "none".to_string() } else { m.range.clone() },
            if m.hemisphere_test { "yes" } else { "no" },
            m.solve_seconds,
            r.paper.map_or("–".into(), |p| format!("{}", p.seconds)),
            r.speedup,
            r.paper_speedup.map_or("–".into(), |x| format!("{x:.1}x")),
            m.counts.pairs_evaluated,
            m.counts.nodes_visited,
            m.counts.nodes_culled_range,
            m.counts.nodes_culled_hemisphere,
            r.brute_seconds,
            r.max_abs_vs_brute,
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use obscura::progress::Monitor;
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::sync::Mutex;

    /// One step's monitor: remembers the last (done, total) it was told, and hands them to the
    /// log when the step drops it.
    struct Recorder<'a> {
        label: String,
        last: (AtomicU64, AtomicU64),
        log: &'a Mutex<Vec<(String, u64, u64)>>,
    }

    impl Monitor for Recorder<'_> {
        fn progress(&self, done: u64, total: u64) {
            self.last.0.fetch_max(done, Ordering::Relaxed);
            self.last.1.store(total, Ordering::Relaxed);
        }
    }

    impl Drop for Recorder<'_> {
        fn drop(&mut self) {
            let (d, t) = (
                self.last.0.load(Ordering::Relaxed),
                self.last.1.load(Ordering::Relaxed),
            );
            self.log.lock().unwrap().push((self.label.clone(), d, t));
        }
    }

    /// Every one of the six configurations gets its own monitor, in order, and each reaches
    /// its total: all the work of all its runs (receivers for brute force; at the paper's
    /// range the octree counts estimated pairs, the same for each run).
    #[test]
    fn each_step_reports_its_progress_to_the_end() {
        let elements = Elements::from_mesh(&obscura::testing::plane(6, 0.0));
        let log = Mutex::new(Vec::new());
        let steps = |label: &str| -> Box<dyn Monitor + '_> {
            Box::new(Recorder {
                label: label.to_string(),
                last: (AtomicU64::new(0), AtomicU64::new(0)),
                log: &log,
            })
        };
        let rows = reproduce("plane", &elements, None, Grouping::PerReceiver, 2, &steps).unwrap();
        assert_eq!(rows.len(), 4);
        let n = elements.len() as u64;
        let log = log.into_inner().unwrap();
        let labels: Vec<&str> = log.iter().map(|(l, _, _)| l.as_str()).collect();
        assert_eq!(labels, ["1/6", "2/6", "3/6", "4/6", "5/6", "6/6"]);
        for (label, done, total) in &log {
            // Brute force runs once, the octree configurations twice.
            let runs = if label == "1/6" || label == "4/6" {
                1
            } else {
                2
            };
            assert_eq!(done, total, "step {label}");
            assert_eq!(total % runs, 0, "step {label}");
            if runs == 1 {
                assert_eq!(*total, n, "step {label}: brute force counts receivers");
            }
        }
    }
}
