//! LU factorisations for the linear blocks of a mode and the impulse equations: a small dense
//! one with partial pivoting for systems of a few to a few dozen unknowns, faer's sparse LU
//! (fill-reducing ordering, symbolic analysis once per pattern) above, and [`Lu`], which picks
//! one by size. A locked chain of N inertias is one linear block of N accelerations and
//! torques whose every row reads the common acceleration: dense elimination fills it in at
//! O(N³), the sparse factorisation costs O(N).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::reborrow::ReborrowMut;
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

/// Systems larger than this are factorised sparsely (by `Lu`).
pub const SPARSE_ABOVE: usize = 24;

/// An LU factorisation with a fixed sparsity pattern: dense for small systems, sparse above
/// [`SPARSE_ABOVE`] unknowns.
#[derive(Debug, Clone)]
pub enum Lu {
    /// Small: dense elimination.
    Dense(DenseLu),
    /// Large: faer's sparse LU.
    Sparse(Box<SparseLu>),
}

impl Lu {
    /// An estimate of the heap bytes it holds: a dense one's matrix and permutation; a sparse
    /// one's matrix and, as for a factor with as much fill-in again, its factors.
    pub(crate) fn heap_bytes(&self) -> usize {
        match self {
            Lu::Dense(d) => (d.a.len() + d.scratch.len()) * 8 + d.perm.len() * 8,
            Lu::Sparse(s) => {
                std::mem::size_of::<SparseLu>()
                    + 3 * s.matrix.compute_nnz() * 16
                    + s.matrix.ncols() * 3 * 8
            }
        }
    }

    /// A zero `n × n` matrix whose non-zeros lie in `pattern` (`(row, col)` pairs).
    pub fn new(n: usize, pattern: &[(usize, usize)]) -> Lu {
        if n > SPARSE_ABOVE {
            if let Some(s) = SparseLu::new(n, pattern) {
                return Lu::Sparse(Box::new(s));
            }
        }
        Lu::Dense(DenseLu::new(n))
    }

    /// Resets every entry to zero.
    pub fn clear(&mut self) {
        match self {
            Lu::Dense(d) => d.clear(),
            Lu::Sparse(s) => s.clear(),
        }
    }

    /// Sets entry `(row, col)`, which must be in the pattern, before factorising.
    pub fn set(&mut self, row: usize, col: usize, v: f64) {
        match self {
            Lu::Dense(d) => d.set(row, col, v),
            Lu::Sparse(s) => s.set(row, col, v),
        }
    }

    /// Factorises; `false` if the matrix is singular.
    pub fn factor(&mut self) -> bool {
        match self {
            Lu::Dense(d) => d.factor(),
            Lu::Sparse(s) => s.factor(),
        }
    }

    /// Solves `A x = b` in place after a successful [`Lu::factor`]; `false` if a finite `b`
    /// gave a solution that is not (a numerically singular matrix the factorisation let
    /// through).
    pub fn solve_in_place(&mut self, b: &mut [f64]) -> bool {
        let finite = |b: &[f64]| b.iter().all(|v| v.is_finite());
        let was_finite = finite(b);
        match self {
            Lu::Dense(d) => d.solve_in_place(b),
            Lu::Sparse(s) => s.solve_in_place(b),
        }
        !was_finite || finite(b)
    }
}

/// faer's sparse LU of a matrix with a fixed pattern: the column-compressed structure and the
/// symbolic factorisation are built once, each [`SparseLu::factor`] is numeric only and
/// allocates nothing.
pub struct SparseLu {
    matrix: SparseColMat<usize, f64>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    scratch: Scratch,
}

/// The working memory of a sparse factorisation and of a one-column solve.
struct Scratch {
    factor: MemBuffer,
    solve: MemBuffer,
}

impl Scratch {
    fn for_lu(symbolic: &SymbolicLu<usize>) -> Scratch {
        Scratch {
            factor: MemBuffer::new(
                symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            ),
            solve: MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq)),
        }
    }
}

impl std::fmt::Debug for SparseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseLu")
            .field("n", &self.matrix.nrows())
            .field("non_zeros", &self.matrix.val().len())
            .finish()
    }
}

impl Clone for SparseLu {
    /// The same pattern and analysis, with scratch space of its own.
    fn clone(&self) -> SparseLu {
        SparseLu {
            matrix: self.matrix.clone(),
            symbolic: self.symbolic.clone(),
            numeric: self.numeric.clone(),
            scratch: Scratch::for_lu(&self.symbolic),
        }
    }
}

impl SparseLu {
    /// The factorisation of `n × n` matrices with the non-zeros `pattern`; `None` if faer
    /// rejects the structure (it is then left to the dense factorisation to report).
    pub fn new(n: usize, pattern: &[(usize, usize)]) -> Option<SparseLu> {
        let mut entries: Vec<(usize, usize)> = pattern.iter().map(|&(r, c)| (c, r)).collect();
        entries.sort_unstable();
        entries.dedup();
        let mut col_ptr = vec![0usize; n + 1];
        for &(c, _) in &entries {
            col_ptr[c + 1] += 1;
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let row_idx: Vec<usize> = entries.iter().map(|&(_, r)| r).collect();
        let structure = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = factorize_symbolic_lu(structure.as_ref(), Default::default()).ok()?;
        Some(SparseLu {
            matrix: SparseColMat::new(structure, vec![0.0; entries.len()]),
            scratch: Scratch::for_lu(&symbolic),
            symbolic,
            numeric: NumericLu::new(),
        })
    }

    /// Resets every entry to zero.
    pub fn clear(&mut self) {
        self.matrix.val_mut().iter_mut().for_each(|v| *v = 0.0);
    }

    /// Sets entry `(row, col)`, found by bisection in its column's sorted rows; an entry
    /// outside the pattern is ignored in release builds.
    pub fn set(&mut self, row: usize, col: usize, v: f64) {
        let structure = self.matrix.symbolic();
        let (start, end) = (structure.col_ptr()[col], structure.col_ptr()[col + 1]);
        let slot = structure.row_idx()[start..end].binary_search(&row);
        debug_assert!(slot.is_ok(), "({row}, {col}) is not in the pattern");
        if let Ok(k) = slot {
            self.matrix.val_mut()[start + k] = v;
        }
    }

    /// Factorises; `false` if faer finds the matrix singular or an entry is not finite.
    pub fn factor(&mut self) -> bool {
        if !self.matrix.val().iter().all(|v| v.is_finite()) {
            return false;
        }
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                self.matrix.as_ref(),
                Par::Seq,
                MemStack::new(&mut self.scratch.factor),
                Default::default(),
            )
            .is_ok()
    }

    /// Solves `A x = b` in place after a successful [`SparseLu::factor`].
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        let n = b.len();
        let mut rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        LuRef::new_unchecked(&self.symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            rhs.rb_mut(),
            Par::Seq,
            MemStack::new(&mut self.scratch.solve),
        );
    }
}

/// Dense LU factors of an `n × n` matrix, stored row-major, with a row permutation.
#[derive(Debug, Clone)]
pub struct DenseLu {
    n: usize,
    a: Vec<f64>,
    perm: Vec<usize>,
    scratch: Vec<f64>,
}

impl DenseLu {
    /// A zero `n × n` matrix.
    pub fn new(n: usize) -> DenseLu {
        DenseLu {
            n,
            a: vec![0.0; n * n],
            perm: (0..n).collect(),
            scratch: vec![0.0; n],
        }
    }

    /// Resets every entry to zero.
    pub fn clear(&mut self) {
        self.a.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Sets entry `(row, col)` before factorising.
    pub fn set(&mut self, row: usize, col: usize, v: f64) {
        self.a[row * self.n + col] = v;
    }

    /// Factorises in place; `false` if the matrix is singular (a pivot that is not finite or
    /// below `1e-14·n` times the largest entry of the whole matrix).
    pub fn factor(&mut self) -> bool {
        let n = self.n;
        let a = &mut self.a;
        for (i, p) in self.perm.iter_mut().enumerate() {
            *p = i;
        }
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !scale.is_finite() {
            return false;
        }
        let tiny = scale * 1e-14 * n as f64;
        for k in 0..n {
            let (mut best, mut piv) = (0.0, k);
            for i in k..n {
                let v = a[i * n + k].abs();
                if v > best {
                    best = v;
                    piv = i;
                }
            }
            if best <= tiny || best == 0.0 {
                return false;
            }
            if piv != k {
                for j in 0..n {
                    a.swap(k * n + j, piv * n + j);
                }
                self.perm.swap(k, piv);
            }
            let d = a[k * n + k];
            for i in k + 1..n {
                let f = a[i * n + k] / d;
                a[i * n + k] = f;
                if f != 0.0 {
                    for j in k + 1..n {
                        a[i * n + j] -= f * a[k * n + j];
                    }
                }
            }
        }
        true
    }

    /// Solves `A x = b` in place (after a successful [`DenseLu::factor`]); allocates nothing.
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        let n = self.n;
        let a = &self.a;
        // Row k of the factors is original row perm[k].
        let y = &mut self.scratch;
        for k in 0..n {
            y[k] = b[self.perm[k]];
        }
        for i in 0..n {
            let mut s = y[i];
            for j in 0..i {
                s -= a[i * n + j] * y[j];
            }
            y[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for j in i + 1..n {
                s -= a[i * n + j] * y[j];
            }
            y[i] = s / a[i * n + i];
        }
        b.copy_from_slice(y);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_permuted_system() {
        let mut lu = DenseLu::new(3);
        let m = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]];
        for (i, row) in m.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                lu.set(i, j, *v);
            }
        }
        assert!(lu.factor());
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = m
            .iter()
            .map(|row| row.iter().zip(&x).map(|(a, b)| a * b).sum())
            .collect();
        lu.solve_in_place(&mut b);
        for (u, v) in b.iter().zip(&x) {
            assert!((u - v).abs() < 1e-14);
        }
    }

    #[test]
    fn reports_singular() {
        let mut lu = DenseLu::new(2);
        lu.set(0, 0, 1.0);
        lu.set(0, 1, 2.0);
        lu.set(1, 0, 2.0);
        lu.set(1, 1, 4.0);
        assert!(!lu.factor());
    }

    /// An arrow matrix (a dense first row and column over a diagonal), like a locked chain's
    /// block: row k couples the common acceleration with its own torque.
    fn arrow(n: usize) -> Vec<(usize, usize, f64)> {
        let mut e = Vec::new();
        for k in 0..n {
            e.push((k, k, 2.0 + k as f64 * 0.1));
            if k > 0 {
                e.push((0, k, 1.0 / (1.0 + k as f64)));
                e.push((k, 0, -0.5 + 0.01 * k as f64));
            }
        }
        e
    }

    #[test]
    fn sparse_and_dense_agree_on_a_large_system() {
        let n = 60;
        let entries = arrow(n);
        let pattern: Vec<(usize, usize)> = entries.iter().map(|&(r, c, _)| (r, c)).collect();
        let mut sparse = Lu::new(n, &pattern);
        assert!(matches!(sparse, Lu::Sparse(_)));
        let mut dense = DenseLu::new(n);
        sparse.clear();
        for &(r, c, v) in &entries {
            sparse.set(r, c, v);
            dense.set(r, c, v);
        }
        assert!(sparse.factor() && dense.factor());
        let b: Vec<f64> = (0..n).map(|k| (k as f64).sin()).collect();
        let (mut xs, mut xd) = (b.clone(), b.clone());
        assert!(sparse.solve_in_place(&mut xs));
        dense.solve_in_place(&mut xd);
        for (s, d) in xs.iter().zip(&xd) {
            assert!((s - d).abs() < 1e-12 * (1.0 + d.abs()), "{s} vs {d}");
        }
        // The residual of the sparse solution.
        for (r, br) in b.iter().enumerate() {
            let ax: f64 = entries
                .iter()
                .filter(|e| e.0 == r)
                .map(|&(_, c, v)| v * xs[c])
                .sum();
            assert!((ax - br).abs() < 1e-12, "row {r}: {ax} vs {br}");
        }
        // Refactorised with other values, on the same pattern.
        let mut clone = sparse.clone();
        clone.clear();
        for &(r, c, v) in &entries {
            clone.set(r, c, if r == c { 2.0 * v } else { v });
        }
        assert!(clone.factor());
    }

    #[test]
    fn a_singular_large_system_is_reported() {
        let n = 40;
        // Row 2 made a copy of row 1 (its diagonal kept in the pattern, at zero):
        // structurally regular, numerically singular.
        let mut entries: Vec<(usize, usize, f64)> =
            arrow(n).into_iter().filter(|e| e.0 != 2).collect();
        entries.extend([(2, 0, -0.49), (2, 1, 2.1), (2, 2, 0.0)]);
        let pattern: Vec<(usize, usize)> = entries.iter().map(|&(r, c, _)| (r, c)).collect();
        let mut lu = Lu::new(n, &pattern);
        for &(r, c, v) in &entries {
            lu.set(r, c, v);
        }
        let mut b = vec![1.0; n];
        assert!(!lu.factor() || !lu.solve_in_place(&mut b));
    }
}
