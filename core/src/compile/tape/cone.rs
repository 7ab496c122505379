//! The part of a tape that some of its outputs need: the instructions they read, directly or
//! through others, and the inputs among them. Evaluating only those gives the same values
//! for those outputs, bit for bit (each instruction reads only its operands), at the cost of
//! the part: the engine's Taylor series of the few condition leaves that sit on zero at an
//! event need a handful of a large model's instructions.

use super::{Op, Tape};

/// The instructions some outputs of a tape need, and the inputs they read
/// ([`Tape::cone_into`]); reusable buffers.
#[derive(Debug, Clone, Default)]
pub(crate) struct Cone {
    /// By instruction: whether it is needed.
    pub(super) needed: Vec<bool>,
    /// By input slot: whether a needed instruction reads it.
    reads: Vec<bool>,
    /// By linear-system and nonlinear-loop plan: whether one of its outputs is needed.
    solves: Vec<bool>,
    newtons: Vec<bool>,
}

impl Cone {
    /// Whether a needed instruction reads input slot `k`.
    pub fn reads(&self, k: usize) -> bool {
        self.reads.get(k).copied().unwrap_or(false)
    }
}

impl Tape {
    /// The instructions that the outputs `outputs` need, and the inputs they read, into
    /// `cone`. One pass back over the instructions (operands come before their readers).
    pub(crate) fn cone_into(&self, outputs: impl IntoIterator<Item = usize>, cone: &mut Cone) {
        fn reset(v: &mut Vec<bool>, n: usize) {
            v.clear();
            v.resize(n, false);
        }
        reset(&mut cone.needed, self.ops.len());
        reset(&mut cone.reads, self.needs[1]);
        reset(&mut cone.solves, self.solves.len());
        reset(&mut cone.newtons, self.newtons.len());
        for k in outputs {
            cone.needed[self.outputs[k] as usize] = true;
        }
        let needed = &mut cone.needed;
        for i in (0..self.ops.len()).rev() {
            let op = self.ops[i];
            needed[i] |= match op {
                Op::Solve(plan) => cone.solves[plan as usize],
                Op::Newton(plan) => cone.newtons[plan as usize],
                _ => false,
            };
            if !needed[i] {
                continue;
            }
            let mut read = |x: u32| needed[x as usize] = true;
            match op {
                Op::Const(_) | Op::Time | Op::Param(_) | Op::DerInput(_) => {}
                Op::Input(k) => cone.reads[k as usize] = true,
                Op::Neg(x)
                | Op::Sin(x)
                | Op::Cos(x)
                | Op::Exp(x)
                | Op::Ln(x)
                | Op::Sqrt(x)
                | Op::Abs(x)
                | Op::Sign(x)
                | Op::Tanh(x)
                | Op::Atan(x)
                | Op::Interp { arg: x, .. } => read(x),
                Op::Add(x, y)
                | Op::Sub(x, y)
                | Op::Mul(x, y)
                | Op::Div(x, y)
                | Op::Pow(x, y)
                | Op::Min(x, y)
                | Op::Max(x, y) => {
                    read(x);
                    read(y);
                }
                Op::Select { start, count, .. } => {
                    for &case in &self.cases[start as usize..(start + count) as usize] {
                        read(case);
                    }
                }
                Op::Solve(plan) => {
                    let plan = &self.solves[plan as usize];
                    for &(_, _, reg) in &self.matrices[plan.matrix as usize].entries {
                        read(reg);
                    }
                    for &reg in &plan.rhs {
                        read(reg);
                    }
                }
                Op::SolveOut { plan, .. } => cone.solves[plan as usize] = true,
                Op::Newton(plan) => {
                    let plan = &self.newtons[plan as usize];
                    for &reg in plan.hoisted() {
                        read(reg);
                    }
                    // The loop's program reads the enclosing inputs itself.
                    cone.reads[..plan.needs()[1]].fill(true);
                }
                Op::NewtonOut { plan, .. } => cone.newtons[plan as usize] = true,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compile::tape::InputLayout;
    use crate::model::expr::Expr;
    use crate::model::ids::{DiscreteId, VarId};

    fn var(k: u32) -> Expr {
        Expr::var(VarId(k))
    }

    /// A tape of `outputs` over three inputs.
    fn tape_of(outputs: &[Expr]) -> Tape {
        let layout = InputLayout::from_vars(&[VarId(0), VarId(1), VarId(2)]);
        Tape::compile(outputs, &layout, "test").unwrap()
    }

    /// Which of the three inputs the cone reads.
    fn reads(cone: &Cone) -> Vec<bool> {
        (0..3).map(|k| cone.reads(k)).collect()
    }

    #[test]
    fn an_output_reads_only_the_inputs_it_depends_on() {
        let tape = tape_of(&[var(0) * var(1), var(2).sin(), var(1) + 1.0]);
        let mut cone = Cone::default();
        tape.cone_into([2], &mut cone);
        assert_eq!(reads(&cone), [false, true, false]);
        tape.cone_into([0, 1], &mut cone);
        assert_eq!(reads(&cone), [true, true, true]);
        // The sine and the input it reads are not needed by the first output.
        tape.cone_into([0], &mut cone);
        assert_eq!(cone.needed.iter().filter(|&&n| n).count(), 3);
        assert!(!cone.reads(2));
    }

    #[test]
    fn a_select_reads_every_case() {
        let tape = tape_of(&[
            var(1) * 3.0,
            Expr::select(DiscreteId(0), vec![var(0).exp(), var(2) * 2.0]),
        ]);
        let mut cone = Cone::default();
        tape.cone_into([1], &mut cone);
        assert_eq!(reads(&cone), [true, false, true]);
    }
}
