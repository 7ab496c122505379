//! Test-only components shared by the component tests.

use clutchwork_core::{Component, Condition, ModelError, Scope};

/// A test clutch (not the library's): open until `t_lock`, then locked (`w_a = w_b`).
pub struct LockingClutch {
    pub t_lock: f64,
}

impl Component for LockingClutch {
    fn type_name(&self) -> &'static str {
        "LockingClutch"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        let mode = s.modes("mode", &["open", "locked"], 0)?;
        s.eq(a.tau() + b.tau(), 0.0)?;
        s.eq_in(mode.is(&[0]), b.tau().clone(), 0.0)?;
        s.constraint_in(mode.is(&[1]), b.w() - a.w())?;
        let cmd = s.time_table("command", vec![self.t_lock, self.t_lock], vec![0.0, 1.0])?;
        s.transition(mode, &[0], 1, Condition::gt(cmd - 0.5), "lock")
    }
}
