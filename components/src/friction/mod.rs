//! Clutches, brakes and friction: Coulomb, static-kinetic, Stribeck and tabulated laws on
//! one stick/slip state machine, the ideal (impulsive) clutch, and the lossy gear (whose
//! mesh and bearing losses stick and roll on the same machine).
//!
//! Sign conventions as in the Modelica Standard Library: for an element between two flanges
//! the relative speed is `w_rel = flange_b.w − flange_a.w` and the friction torque `tau`
//! acts as `flange_b.tau = tau`, `flange_a.tau = −tau` (cut torques into the element), so
//! the body on the `b` side feels `−tau` and the one on the `a` side `+tau`; while sliding
//! `tau` has the sign of `w_rel` (it opposes the relative motion). Elements against a
//! support (brake, bearing) take the relative speed `w_rel = w − support.w` and carry
//! `flange_a.tau + flange_b.tau = tau`, `support.tau = −tau`.
//!
//! Every friction element runs the same machine (modes `free`, `stuck`, `forward`,
//! `backward`):
//! - stuck: the kinematic constraint `w_rel = 0`; `tau` is the holding torque the rest of
//!   the model asks for; it breaks away forward when `tau > tau0_max` and backward when
//!   `tau < −tau0_max` (`tau0_max` the static limit);
//! - sliding forward / backward: `tau = ±tau_sliding(|w_rel|)` from the friction law (at
//!   breakaway the torque drops from the static limit to the sliding value, the library's
//!   hysteresis); it sticks again when `w_rel` crosses zero, and if the holding torque
//!   needed then exceeds the limit, the same event slides on in the other direction;
//! - free (normal force `≤ 0`, which takes priority): `tau = 0`; when the normal force
//!   becomes positive it slides by the sign of `w_rel`, or sticks if `w_rel = 0`.
//!
//! Every element starts free and the event iteration at the start decides its mode from the
//! initial values (the library's `initial()` terms): an engaged clutch with `w_rel ≠ 0`
//! starts sliding.
//!
//! Relation to the library: its `startForward`/`startBackward` flags mark the instant
//! between a breakaway and the first step of sliding (the mode stays `Stuck` for one more
//! event, ~1e-10 s). Here the breakaway enters the sliding mode directly: the engine gives
//! a guard that sits on zero after an event the sign it is heading to, so the relative
//! speed's return through zero is still noticed and the first instant needs no mode of its
//! own. The two library events of a breakaway are one event here.

mod elements;
mod gear;
mod ideal;
mod law;
mod machine;
mod rolling;
mod sliding;

pub use elements::{BearingFriction, Brake, Clutch, OneWayClutch};
pub use gear::LossyGear;
pub use ideal::IdealClutch;
pub use law::FrictionLaw;
pub(crate) use rolling::rolling;
pub use rolling::RollingResistance;
pub use sliding::{MassWithStopAndFriction, SupportFriction, TranslationalBrake};
