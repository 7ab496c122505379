//! A sparse square linear solver by block lower-triangular decomposition: the pattern is
//! matched and ordered once (Hopcroft–Karp, Tarjan); each solve factorises the diagonal
//! blocks ([`Lu`]: densely, sparsely above [`crate::compile::linalg::SPARSE_ABOVE`] unknowns) and
//! substitutes forward. The impulse equations of a model are mostly
//! one-unknown rows, with a few coupled blocks where constraints meet: this costs what those
//! blocks cost, not the cube of the whole system.

use crate::compile::linalg::Lu;
use crate::compile::structure::{block_order, perfect_matching};

/// One diagonal block: its rows, the columns they solve for, and its factors.
#[derive(Debug, Clone)]
struct Block {
    rows: Vec<usize>,
    cols: Vec<usize>,
    lu: Lu,
}

/// A linear system with a fixed sparsity pattern, solved block by block.
#[derive(Debug, Clone)]
pub struct BlockSolver {
    blocks: Vec<Block>,
    /// `(block, position)` of each row and each column.
    row_at: Vec<(usize, usize)>,
    col_at: Vec<(usize, usize)>,
    /// Entries outside the diagonal blocks, per row: `(column, value)`.
    off: Vec<Vec<(usize, f64)>>,
    x: Vec<f64>,
    local: Vec<f64>,
}

impl BlockSolver {
    /// A solver for the pattern `adj` (`adj[row]` lists its columns), or `None` if it is
    /// structurally singular.
    pub fn new(adj: &[Vec<usize>]) -> Option<BlockSolver> {
        let n = adj.len();
        let (matching, row_of) = perfect_matching(adj, n)?;
        let order = block_order(adj, &row_of);
        let mut row_at = vec![(0, 0); n];
        let mut col_at = vec![(0, 0); n];
        let blocks: Vec<Block> = order
            .into_iter()
            .enumerate()
            .map(|(b, rows)| {
                let cols: Vec<usize> = rows.iter().map(|&r| matching[r]).collect();
                for (k, &r) in rows.iter().enumerate() {
                    row_at[r] = (b, k);
                }
                for (k, &c) in cols.iter().enumerate() {
                    col_at[c] = (b, k);
                }
                // The block's own entries, in its local numbering.
                let col_at = &col_at;
                let pattern: Vec<(usize, usize)> = rows
                    .iter()
                    .enumerate()
                    .flat_map(|(k, &r)| {
                        adj[r].iter().filter_map(move |&c| {
                            let (cb, ck) = col_at[c];
                            (cb == b).then_some((k, ck))
                        })
                    })
                    .collect();
                Block {
                    lu: Lu::new(rows.len(), &pattern),
                    rows,
                    cols,
                }
            })
            .collect();
        Some(BlockSolver {
            blocks,
            row_at,
            col_at,
            off: vec![Vec::new(); n],
            x: vec![0.0; n],
            local: Vec::with_capacity(n),
        })
    }

    /// Clears every entry before a new assembly.
    pub fn clear(&mut self) {
        for b in &mut self.blocks {
            b.lu.clear();
        }
        for o in &mut self.off {
            o.clear();
        }
    }

    /// Sets entry `(row, col)` (which must be in the pattern given to [`BlockSolver::new`]).
    pub fn set(&mut self, row: usize, col: usize, v: f64) {
        let (rb, rk) = self.row_at[row];
        let (cb, ck) = self.col_at[col];
        if rb == cb {
            self.blocks[rb].lu.set(rk, ck, v);
        } else if v != 0.0 {
            self.off[row].push((col, v));
        }
    }

    /// Factorises the diagonal blocks; on a singular one, the error lists its columns.
    pub fn factor(&mut self) -> Result<(), Vec<usize>> {
        for b in &mut self.blocks {
            if !b.lu.factor() {
                return Err(b.cols.clone());
            }
        }
        Ok(())
    }

    /// Solves `A x = b` in place: `b` is indexed by row on entry and `x` by column on exit.
    /// Allocates nothing.
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        let (x, local) = (&mut self.x, &mut self.local);
        for block in &mut self.blocks {
            local.clear();
            for &r in &block.rows {
                let mut v = b[r];
                for &(c, a) in &self.off[r] {
                    v -= a * x[c];
                }
                local.push(v);
            }
            // A singular block the factorisation let through leaves non-finite values, which
            // the caller sees in its next residual.
            block.lu.solve_in_place(local);
            for (&c, &v) in block.cols.iter().zip(local.iter()) {
                x[c] = v;
            }
        }
        b.copy_from_slice(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_block_triangular_system() {
        // Rows: x0 = 1; 2 x1 + x2 = 5, x1 − x2 = x0 (a 2×2 block after x0); x3 = x2 + x1.
        let adj = vec![vec![0], vec![1, 2], vec![0, 1, 2], vec![1, 2, 3]];
        let mut s = BlockSolver::new(&adj).unwrap();
        assert_eq!(s.blocks.len(), 3);
        s.clear();
        s.set(0, 0, 1.0);
        s.set(1, 1, 2.0);
        s.set(1, 2, 1.0);
        s.set(2, 0, -1.0);
        s.set(2, 1, 1.0);
        s.set(2, 2, -1.0);
        s.set(3, 1, -1.0);
        s.set(3, 2, -1.0);
        s.set(3, 3, 1.0);
        assert!(s.factor().is_ok());
        let mut b = vec![1.0, 5.0, 0.0, 0.0];
        s.solve_in_place(&mut b);
        // x1 − x2 = 1 and 2 x1 + x2 = 5 ⇒ x1 = 2, x2 = 1; x3 = 3.
        let expect = [1.0, 2.0, 1.0, 3.0];
        for (x, e) in b.iter().zip(expect) {
            assert!((x - e).abs() < 1e-14, "{b:?}");
        }
    }

    #[test]
    fn rejects_a_structurally_singular_pattern() {
        assert!(BlockSolver::new(&[vec![0], vec![0]]).is_none());
    }
}
