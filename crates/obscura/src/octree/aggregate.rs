//! Representative elements in every octree node: the surface-element hierarchy of Bunnell
//! (GPU Gems 2, ch. 14) that Wassenius names as future work, built on his octree.
//!
//! A node's aggregate is a disk with
//! - area A = Σ A_j (the `+A` of eq. 1's denominator),
//! - position = area-weighted mean of the element positions,
//! - *area vector* N = Σ w_j A_j n_j (w_j: the emitter weight of the current pass, 1 in a
//!   single pass); the disk's normal is N/|N| and the numerator's area is |N|.
//!
//! With the area vector, the aggregate's numerator A·cosθE becomes max(0, −N·d)/r: exact for a
//! flat cluster, and for a curved one the net projected area (it under-counts clusters whose
//! normals spread widely — which is why the opening criterion only accepts far, small nodes).
//!
//! All aggregates come from f64 prefix sums over the Morton-ordered elements, since every node
//! is a contiguous element range: O(n + nodes), no recursion.

use super::Octree;
use crate::element::{Element, Elements};

/// Per-node representative disks, indexed like `Octree::nodes`: `disks` holds each node's disk
/// as an element (centre, normal N/|N|, total area A; `vertex` = node index), the same fields
/// the form-factor kernel reads for elements.
#[derive(Clone, Debug, Default)]
pub struct Aggregates {
    pub disks: Elements,
    /// |N|: the weighted, projected area used in the numerator.
    pub weighted_area: Vec<f32>,
}

impl Aggregates {
    /// Aggregates of every node, with per-element weights (`None` = all 1).
    pub fn build(tree: &Octree, weights: Option<&[f32]>) -> Aggregates {
        let e = &tree.elements;
        let n = e.len();
        // Prefix sums: [A, A·x, A·y, A·z, wA·nx, wA·ny, wA·nz].
        let mut prefix = vec![[0.0f64; 7]; n + 1];
        for k in 0..n {
            let a = e.area[k] as f64;
            let wa = a * weights.map_or(1.0, |w| w[k] as f64);
            let p = prefix[k];
            prefix[k + 1] = [
                p[0] + a,
                p[1] + a * e.x[k] as f64,
                p[2] + a * e.y[k] as f64,
                p[3] + a * e.z[k] as f64,
                p[4] + wa * e.nx[k] as f64,
                p[5] + wa * e.ny[k] as f64,
                p[6] + wa * e.nz[k] as f64,
            ];
        }
        let m = tree.nodes.len();
        let mut g = Aggregates {
            disks: Elements {
                center: e.center,
                scale: e.scale,
                vertex_count: m,
                ..Elements::default()
            },
            weighted_area: Vec::with_capacity(m),
        };
        for (i, node) in tree.nodes.iter().enumerate() {
            let (a, b) = (
                &prefix[node.first as usize],
                &prefix[(node.first + node.count) as usize],
            );
            let s: [f64; 7] = std::array::from_fn(|i| b[i] - a[i]);
            let area = s[0];
            let centre = if area > 0.0 {
                [s[1] / area, s[2] / area, s[3] / area]
            } else {
                // Zero-area node: any point inside will do; it contributes nothing.
                [node.lo[0] as f64, node.lo[1] as f64, node.lo[2] as f64]
            };
            let len = (s[4] * s[4] + s[5] * s[5] + s[6] * s[6]).sqrt();
            let normal = if len > 0.0 {
                [s[4] / len, s[5] / len, s[6] / len]
            } else {
                [0.0, 0.0, 1.0]
            };
            g.disks.push(
                Element {
                    position: centre.map(|c| c as f32),
                    normal: normal.map(|c| c as f32),
                    area: area as f32,
                },
                i as u32,
            );
            g.weighted_area.push(len as f32);
        }
        g
    }
}

impl Aggregates {
    /// The same aggregates with reversed normals (for the back-face emitter convention).
    pub fn reversed(&self) -> Aggregates {
        Aggregates {
            disks: self.disks.with_reversed_normals(),
            weighted_area: self.weighted_area.clone(),
        }
    }

    /// Copies the aggregates of `nodes` into `disks` (as elements) and their |N| into
    /// `weighted_area`, replacing what was there.
    pub fn gather(&self, nodes: &[u32], disks: &mut Elements, weighted_area: &mut Vec<f32>) {
        let fields = [
            (&mut disks.x, &self.disks.x),
            (&mut disks.y, &self.disks.y),
            (&mut disks.z, &self.disks.z),
            (&mut disks.nx, &self.disks.nx),
            (&mut disks.ny, &self.disks.ny),
            (&mut disks.nz, &self.disks.nz),
            (&mut disks.area, &self.disks.area),
        ];
        for (dst, src) in fields {
            dst.clear();
            dst.extend(nodes.iter().map(|&i| src[i as usize]));
        }
        weighted_area.clear();
        weighted_area.extend(nodes.iter().map(|&i| self.weighted_area[i as usize]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::{Element, Elements};

    fn flat_elements(n: usize) -> Elements {
        let mut e = Elements {
            scale: 1.0,
            ..Elements::default()
        };
        for k in 0..n {
            let p = [(k % 7) as f32 * 0.1 - 0.3, (k / 7) as f32 * 0.1 - 0.3, 0.0];
            e.push(
                Element {
                    position: p,
                    normal: [0.0, 0.0, 1.0],
                    area: 0.001 * (1 + k % 3) as f32,
                },
                k as u32,
            );
        }
        e.vertex_count = n;
        e
    }

    #[test]
    fn aggregates_preserve_total_area_and_flat_normals() {
        let e = flat_elements(49);
        let tree = Octree::build(&e, 4);
        let g = Aggregates::build(&tree, None);
        let total: f32 = e.area.iter().sum();
        assert!((g.disks.area[0] - total).abs() < 1e-6);
        for (i, node) in tree.nodes.iter().enumerate() {
            let sum: f32 = tree.elements.area[node.elements()].iter().sum();
            assert!((g.disks.area[i] - sum).abs() < 1e-6, "node {i}");
            // A flat cluster: |N| = A and the normal is the plane's.
            assert!((g.weighted_area[i] - g.disks.area[i]).abs() < 1e-6);
            assert_eq!(g.disks.nz[i], 1.0);
            // The centre lies in the node's bounds.
            assert!(g.disks.x[i] >= node.lo[0] - 1e-6 && g.disks.x[i] <= node.hi[0] + 1e-6);
        }
    }

    #[test]
    fn weights_scale_the_area_vector_only() {
        let e = flat_elements(20);
        let tree = Octree::build(&e, 4);
        let half = vec![0.5f32; 20];
        let g = Aggregates::build(&tree, Some(&half));
        assert!((g.weighted_area[0] - 0.5 * g.disks.area[0]).abs() < 1e-6);
    }
}
