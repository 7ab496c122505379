//! A small dense LU factorisation with partial pivoting, for the linear blocks of a mode and
//! the impulse equations (systems of a few to a few dozen unknowns).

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

    /// The dimension.
    pub fn n(&self) -> usize {
        self.n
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
}
