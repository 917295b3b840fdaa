//! A symmetric sparse matrix (compressed rows) and the preconditioned conjugate-gradient
//! method with a Jacobi (diagonal) preconditioner (Hestenes & Stiefel 1952; Saad, *Iterative
//! Methods for Sparse Linear Systems*, 2nd ed., algorithm 9.1), for the least-squares vertex
//! fit ([`super::fit`]).
//!
//! Written here rather than taken from a crate: the fit needs one symmetric positive definite
//! solve with a mesh-adjacency pattern, which is about a hundred lines; the maintained sparse
//! crates (`faer`, `nalgebra-sparse`, `sprs`) bring tens of thousands of lines and minutes of
//! compile time to the default build for it. Everything runs in a fixed order on one thread
//! (matrix-vector products row by row, dot products left to right), so the result does not
//! depend on the thread count; the fit's systems have at most a few million unknowns and
//! converge in tens to hundreds of iterations, a small part of the AO sampling's time.

/// A square sparse matrix in compressed-row form (`row_starts.len()` = rows + 1, columns
/// sorted within each row, no duplicates).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CsrMatrix {
    pub row_starts: Vec<usize>,
    pub columns: Vec<u32>,
    pub values: Vec<f64>,
}

impl CsrMatrix {
    /// The `n × n` matrix that sums the `(row, column, value)` triplets (duplicates are added,
    /// in the order given). Triplets out of range are a programmer error (debug assert; left
    /// out in release builds).
    pub fn from_triplets(n: usize, mut triplets: Vec<(u32, u32, f64)>) -> CsrMatrix {
        triplets.retain(|&(r, c, _)| {
            let ok = (r as usize) < n && (c as usize) < n;
            debug_assert!(ok, "triplet ({r}, {c}) outside a {n} × {n} matrix");
            ok
        });
        // Stable: duplicates are summed in the order given, so the sums are reproducible.
        triplets.sort_by_key(|&(r, c, _)| (r, c));
        let mut m = CsrMatrix {
            row_starts: vec![0; n + 1],
            columns: Vec::with_capacity(triplets.len()),
            values: Vec::with_capacity(triplets.len()),
        };
        let mut last: Option<(u32, u32)> = None;
        for (r, c, v) in triplets {
            if last == Some((r, c)) {
                *m.values.last_mut().expect("a previous entry") += v;
            } else {
                m.columns.push(c);
                m.values.push(v);
                m.row_starts[r as usize + 1] += 1;
                last = Some((r, c));
            }
        }
        for i in 0..n {
            m.row_starts[i + 1] += m.row_starts[i];
        }
        m
    }

    /// Number of rows (= columns).
    pub fn size(&self) -> usize {
        self.row_starts.len().saturating_sub(1)
    }

    /// `y = A x`.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        debug_assert_eq!(x.len(), self.size());
        debug_assert_eq!(y.len(), self.size());
        for (i, yi) in y.iter_mut().enumerate() {
            let (s, e) = (self.row_starts[i], self.row_starts[i + 1]);
            *yi = self.columns[s..e]
                .iter()
                .zip(&self.values[s..e])
                .map(|(&c, &v)| v * x[c as usize])
                .sum();
        }
    }

    /// The diagonal (0 where a row has no diagonal entry).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.size())
            .map(|i| {
                let (s, e) = (self.row_starts[i], self.row_starts[i + 1]);
                self.columns[s..e]
                    .iter()
                    .position(|&c| c as usize == i)
                    .map_or(0.0, |k| self.values[s + k])
            })
            .collect()
    }
}

/// When conjugate gradients stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgOptions {
    /// Stop when ‖b − A x‖ ≤ `tolerance` · ‖b‖.
    pub tolerance: f64,
    pub max_iterations: usize,
}

impl Default for CgOptions {
    fn default() -> Self {
        CgOptions {
            tolerance: 1e-8,
            max_iterations: 2000,
        }
    }
}

/// What conjugate gradients did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct CgStats {
    pub iterations: usize,
    /// ‖b − A x‖ / ‖b‖ at the end (0 for b = 0).
    pub relative_residual: f64,
    pub converged: bool,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves `A x = b` for a symmetric positive definite `A` by conjugate gradients with the
/// Jacobi preconditioner, from the initial guess in `x` (overwritten with the solution).
/// Rows whose diagonal is not positive are not preconditioned (their scale is 1). Returns the
/// iterations made and the final relative residual; `converged` is false when
/// `max_iterations` ran out first (then `x` is the last iterate, still the best estimate).
pub fn conjugate_gradients(
    a: &CsrMatrix,
    b: &[f64],
    x: &mut [f64],
    options: &CgOptions,
) -> CgStats {
    let n = a.size();
    debug_assert_eq!(b.len(), n);
    debug_assert_eq!(x.len(), n);
    let inv_diag: Vec<f64> = a
        .diagonal()
        .into_iter()
        .map(|d| if d > 0.0 { 1.0 / d } else { 1.0 })
        .collect();
    let b_norm = dot(b, b).sqrt();
    if b_norm == 0.0 {
        x.fill(0.0);
        return CgStats {
            iterations: 0,
            relative_residual: 0.0,
            converged: true,
        };
    }
    let mut r = vec![0.0; n];
    a.multiply(x, &mut r);
    for (ri, bi) in r.iter_mut().zip(b) {
        *ri = bi - *ri;
    }
    let mut z: Vec<f64> = r.iter().zip(&inv_diag).map(|(r, d)| r * d).collect();
    let mut p = z.clone();
    let mut ap = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let mut residual = dot(&r, &r).sqrt() / b_norm;
    let mut iterations = 0;
    while residual > options.tolerance && iterations < options.max_iterations {
        a.multiply(&p, &mut ap);
        let pap = dot(&p, &ap);
        if pap.is_nan() || pap <= 0.0 {
            break; // not positive definite along p (or p = 0): no further progress
        }
        let alpha = rz / pap;
        for (xi, pi) in x.iter_mut().zip(&p) {
            *xi += alpha * pi;
        }
        for (ri, api) in r.iter_mut().zip(&ap) {
            *ri -= alpha * api;
        }
        for ((zi, ri), di) in z.iter_mut().zip(&r).zip(&inv_diag) {
            *zi = ri * di;
        }
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for (pi, zi) in p.iter_mut().zip(&z) {
            *pi = zi + beta * *pi;
        }
        iterations += 1;
        residual = dot(&r, &r).sqrt() / b_norm;
    }
    CgStats {
        iterations,
        relative_residual: residual,
        converged: residual <= options.tolerance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gaussian elimination with partial pivoting: the dense reference.
    fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
        let n = b.len();
        for k in 0..n {
            let p = (k..n)
                .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
                .unwrap();
            a.swap(k, p);
            b.swap(k, p);
            let pivot = a[k].clone();
            for i in k + 1..n {
                let f = a[i][k] / pivot[k];
                for (aij, pkj) in a[i][k..].iter_mut().zip(&pivot[k..]) {
                    *aij -= f * pkj;
                }
                b[i] -= f * b[k];
            }
        }
        let mut x = vec![0.0; n];
        for k in (0..n).rev() {
            let s: f64 = (k + 1..n).map(|j| a[k][j] * x[j]).sum();
            x[k] = (b[k] - s) / a[k][k];
        }
        x
    }

    #[test]
    fn conjugate_gradients_match_a_dense_solve() {
        // A random SPD matrix with a sparse pattern: BᵀB + diag, B with 3 entries a row.
        let n = 40;
        let mut rng = crate::testing::Lcg(7);
        let mut b_rows = vec![vec![0.0; n]; n];
        for row in b_rows.iter_mut() {
            for _ in 0..3 {
                row[(rng.next_f64() * n as f64) as usize % n] += rng.next_f64() - 0.5;
            }
        }
        let mut dense = vec![vec![0.0; n]; n];
        let mut triplets = Vec::new();
        for (i, row) in dense.iter_mut().enumerate() {
            for (j, entry) in row.iter_mut().enumerate() {
                let v: f64 = b_rows.iter().map(|b| b[i] * b[j]).sum::<f64>()
                    + if i == j { 0.1 + i as f64 } else { 0.0 };
                *entry = v;
                if v != 0.0 {
                    // Split into two triplets to exercise the summing of duplicates.
                    triplets.push((i as u32, j as u32, 0.25 * v));
                    triplets.push((i as u32, j as u32, 0.75 * v));
                }
            }
        }
        let a = CsrMatrix::from_triplets(n, triplets);
        let rhs: Vec<f64> = (0..n).map(|_| rng.next_f64() - 0.3).collect();
        let want = dense_solve(dense, rhs.clone());
        let mut x = vec![0.0; n];
        let stats = conjugate_gradients(&a, &rhs, &mut x, &CgOptions::default());
        assert!(stats.converged, "{stats:?}");
        assert!(stats.iterations <= n + 5, "{stats:?}");
        for (got, want) in x.iter().zip(&want) {
            assert!(
                (got - want).abs() <= 1e-6 * (1.0 + want.abs()),
                "{got} vs {want}"
            );
        }
        // A zero right-hand side gives zero at once.
        let mut x = vec![1.0; n];
        let s = conjugate_gradients(&a, &vec![0.0; n], &mut x, &CgOptions::default());
        assert_eq!((s.iterations, x), (0, vec![0.0; n]));
    }

    #[test]
    fn triplets_are_summed_and_sorted_into_rows() {
        let m =
            CsrMatrix::from_triplets(3, vec![(2, 0, 1.0), (0, 1, 2.0), (2, 0, 3.0), (0, 0, 5.0)]);
        assert_eq!(m.row_starts, vec![0, 2, 2, 3]);
        assert_eq!(m.columns, vec![0, 1, 0]);
        assert_eq!(m.values, vec![5.0, 2.0, 4.0]);
        assert_eq!(m.diagonal(), vec![5.0, 0.0, 0.0]);
        let mut y = vec![0.0; 3];
        m.multiply(&[1.0, 10.0, 100.0], &mut y);
        assert_eq!(y, vec![25.0, 0.0, 4.0]);
    }
}
