//! A box-constrained convex QP, `min ½ xᵀPx + qᵀx  s.t.  lower ≤ x ≤ upper`, solved with Clarabel.
//!
//! The solver is built once per problem size and reused: every solve only updates the values of
//! `P`, `q` and `b` (`update_P/q/b`). Clarabel allows that only with presolve off and structural
//! zeros kept, so `P` is stored as its full upper triangle and `A = [I; −I]` never changes.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use nalgebra::{DMatrix, DVector};

use crate::KinematicsError;

/// Reusable QP workspace for `n` variables.
pub(crate) struct BoxQp {
    n: usize,
    solver: DefaultSolver<f64>,
    /// Upper triangle of `P`, column by column.
    p_values: Vec<f64>,
    q: Vec<f64>,
    /// `[upper; −lower]`.
    b: Vec<f64>,
    /// The last solution.
    x: DVector<f64>,
    /// Interior-point iterations of the last solve.
    iterations: u32,
}

impl std::fmt::Debug for BoxQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BoxQp")
            .field("n", &self.n)
            .field("iterations", &self.iterations)
            .finish_non_exhaustive()
    }
}

impl BoxQp {
    /// Builds the solver for `n` variables (`n ≥ 1`).
    pub(crate) fn new(n: usize) -> Result<Self, KinematicsError> {
        let upper_len = n * (n + 1) / 2;
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::with_capacity(upper_len);
        colptr.push(0);
        for col in 0..n {
            rowval.extend(0..=col);
            colptr.push(rowval.len());
        }
        // A representative problem: P = I, q = 0, bounds ±1. Equilibration is off, so the first
        // problem's scaling never leaks into later ones.
        let mut p_values = vec![0.0; upper_len];
        for col in 0..n {
            p_values[col * (col + 1) / 2 + col] = 1.0;
        }
        let p = CscMatrix::new(n, n, colptr, rowval, p_values.clone());
        let a_colptr = (0..=n).map(|c| 2 * c).collect();
        let a_rowval = (0..n).flat_map(|c| [c, n + c]).collect();
        let a_values = (0..n).flat_map(|_| [1.0, -1.0]).collect();
        let a = CscMatrix::new(2 * n, n, a_colptr, a_rowval, a_values);
        let q = vec![0.0; n];
        let b = vec![1.0; 2 * n];
        let settings = DefaultSettings {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            equilibrate_enable: false,
            max_iter: 50,
            iterative_refinement_enable: false,
            max_step_fraction: 0.999,
            ..DefaultSettings::default()
        };
        let solver = DefaultSolver::new(&p, &q, &a, &b, &[NonnegativeConeT(2 * n)], settings)
            .map_err(|e| KinematicsError::Solver {
                status: format!("setup failed: {e}"),
            })?;
        Ok(Self {
            n,
            solver,
            p_values,
            q,
            b,
            x: DVector::zeros(n),
            iterations: 0,
        })
    }

    /// Interior-point iterations of the last solve.
    pub(crate) fn iterations(&self) -> u32 {
        self.iterations
    }

    /// Solves with the given data (`p` symmetric; only its upper triangle is read) and returns
    /// the minimiser, projected onto the box to remove the interior-point method's round-off.
    pub(crate) fn solve(
        &mut self,
        p: &DMatrix<f64>,
        q: &DVector<f64>,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<&DVector<f64>, KinematicsError> {
        let n = self.n;
        let mut k = 0;
        for col in 0..n {
            for row in 0..=col {
                self.p_values[k] = p[(row, col)];
                k += 1;
            }
        }
        self.q.copy_from_slice(q.as_slice());
        self.b[..n].copy_from_slice(upper);
        for (b, &l) in self.b[n..].iter_mut().zip(lower) {
            *b = -l;
        }
        let update = |e: clarabel::solver::DataUpdateError| KinematicsError::Solver {
            status: format!("data update failed: {e}"),
        };
        self.solver.update_P(&self.p_values).map_err(update)?;
        self.solver.update_q(&self.q).map_err(update)?;
        self.solver.update_b(&self.b).map_err(update)?;
        self.solver.solve();
        let solution = &self.solver.solution;
        self.iterations = solution.iterations;
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            status => {
                return Err(KinematicsError::Solver {
                    status: format!("{status:?}"),
                });
            }
        }
        for ((x, &s), (&l, &u)) in self
            .x
            .iter_mut()
            .zip(&solution.x)
            .zip(lower.iter().zip(upper))
        {
            *x = s.clamp(l, u);
        }
        Ok(&self.x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force reference for a 2-variable box QP: the minimiser is on a vertex, an edge or in
    /// the interior; try every active set.
    fn brute_force_2d(p: &DMatrix<f64>, q: &DVector<f64>, lo: [f64; 2], hi: [f64; 2]) -> [f64; 2] {
        let f = |x: [f64; 2]| {
            let v = DVector::from_row_slice(&x);
            0.5 * (v.transpose() * p * &v)[(0, 0)] + q.dot(&v)
        };
        let mut best = [lo[0], lo[1]];
        let mut best_f = f64::INFINITY;
        let mut consider = |x: [f64; 2]| {
            if (0..2).all(|i| x[i] >= lo[i] - 1e-12 && x[i] <= hi[i] + 1e-12) && f(x) < best_f {
                best_f = f(x);
                best = x;
            }
        };
        // Interior: P x = -q.
        let det = p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(1, 0)];
        consider([
            (-q[0] * p[(1, 1)] + q[1] * p[(0, 1)]) / det,
            (-q[1] * p[(0, 0)] + q[0] * p[(1, 0)]) / det,
        ]);
        for &x0 in &[lo[0], hi[0]] {
            consider([x0, (-q[1] - p[(1, 0)] * x0) / p[(1, 1)]]);
            for &x1 in &[lo[1], hi[1]] {
                consider([x0, x1]);
            }
        }
        for &x1 in &[lo[1], hi[1]] {
            consider([(-q[0] - p[(0, 1)] * x1) / p[(0, 0)], x1]);
        }
        best
    }

    #[test]
    fn reused_solver_matches_brute_force_on_changing_data() {
        let mut qp = BoxQp::new(2).unwrap();
        let cases = [
            (
                [[2.0, 0.5], [0.5, 1.0]],
                [-4.0, 1.0],
                [-1.0, -1.0],
                [1.0, 1.0],
            ),
            (
                [[1.0, 0.0], [0.0, 1.0]],
                [0.1, -0.2],
                [-1.0, -1.0],
                [1.0, 1.0],
            ),
            (
                [[5.0, -2.0], [-2.0, 3.0]],
                [10.0, 10.0],
                [-0.5, 0.0],
                [0.5, 2.0],
            ),
            (
                [[0.01, 0.0], [0.0, 100.0]],
                [-1.0, 1.0],
                [-3.0, -3.0],
                [2.0, 3.0],
            ),
        ];
        for (p, q, lo, hi) in cases {
            let p = DMatrix::from_row_slice(2, 2, &[p[0][0], p[0][1], p[1][0], p[1][1]]);
            let q = DVector::from_row_slice(&q);
            let x = qp.solve(&p, &q, &lo, &hi).unwrap().clone();
            let reference = brute_force_2d(&p, &q, lo, hi);
            for i in 0..2 {
                assert!((x[i] - reference[i]).abs() < 1e-6, "{x} vs {reference:?}");
            }
        }
    }
}
