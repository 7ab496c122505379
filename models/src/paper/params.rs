//! The parameters of the paper's simulated vehicle (Table 1) and test rig (Table 2), and
//! every value the paper leaves open, in one place, each with the reason for its value.
//!
//! Derived values follow the tables: `K_e = K_T = (U_N − I_N·R_a)/ω_N`,
//! `J_v = M·r_w²/G²`, resistance torques `f·M·g·r_w/G`.

use std::f64::consts::PI;

/// r/min → rad/s.
pub fn rpm(n: f64) -> f64 {
    n * PI / 30.0
}

/// rad/s → r/min.
pub fn to_rpm(w: f64) -> f64 {
    w * 30.0 / PI
}

/// How the clutch engages.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Engagement {
    /// The paper's ideal clutch: an instantaneous, momentum-conserving lock-up (eq. 12).
    Impulsive,
    /// A rapid but finite engagement: the sides slip under the clutch torque `torque` (N·m)
    /// until they synchronise (eqs. 6–11), then lock.
    Slipping {
        /// The clutch torque while synchronising (N·m).
        torque: f64,
    },
}

/// Table 1: the simulated lightweight EV and its hub DC motor, and the open values.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    /// Rated voltage U_N (V). Table 1.
    pub rated_voltage: f64,
    /// Rated current I_N (A), the per-unit base of current. Table 1.
    pub rated_current: f64,
    /// Rated speed n_N (r/min). Table 1.
    pub rated_speed_rpm: f64,
    /// Armature resistance R_a (Ω). Table 1.
    pub r_a: f64,
    /// Motor inertia J_e (kg·m²). Table 1.
    pub j_e: f64,
    /// Full-load gross mass M_v (kg). Table 1.
    pub mass: f64,
    /// Tyre radius r_w (m). Table 1.
    pub wheel_radius: f64,
    /// Gear ratio G (1: direct drive). Table 1.
    pub gear_ratio: f64,
    /// Static coefficient of rolling friction f_s. Table 1 (three times f_r, §4).
    pub f_static: f64,
    /// Dynamic coefficient of rolling friction f_r. Table 1.
    pub f_dynamic: f64,
    /// Gravity (m/s²).
    pub g: f64,
    /// Open: armature inductance L_a (H). 5 mH (τ_a = L_a/R_a = 0.1 s) is typical of a hub
    /// motor of this rating; with `direct_margin` it puts the direct start's breakaway (eq.
    /// 26) 0.2 s after the voltage is applied, as Fig. 5(a) shows — so that claim is a
    /// consistency check of these two choices, not an independent prediction.
    pub l_a: f64,
    /// Open: the direct start's armature voltage over the least that moves the vehicle,
    /// `R_a·T_s/K` (§4: "on the premise of the minimum tractive torque"). 1.15: a 15 % margin.
    pub direct_margin: f64,
    /// Open: the idle speed of the clutch start (r/min). Fig. 5(a): "approximately 30 r/min".
    pub idle_rpm: f64,
    /// How the clutch engages: the paper's ideal clutch, an instantaneous lock-up (eq. 12).
    /// Its Figs. 6 and 7 distinguish engagement from lock-up, so its simulation seems to have
    /// engaged in a finite time; the study runs that variant too, with
    /// [`Vehicle::engagement_torque`].
    pub engagement: Engagement,
    /// Open: when the start begins (s). Fig. 5: "at time instant 1 s".
    pub start: f64,
    /// Open: the end of the starting period (s). Fig. 5(b): "from 1 s to 20 s".
    pub stop: f64,
}

impl Vehicle {
    /// Table 1 with the open values chosen as documented on each field.
    pub fn table1() -> Vehicle {
        Vehicle {
            rated_voltage: 60.0,
            rated_current: 56.0,
            rated_speed_rpm: 540.0,
            r_a: 0.05,
            j_e: 0.5,
            mass: 1000.0,
            wheel_radius: 0.3,
            gear_ratio: 1.0,
            f_static: 0.03,
            f_dynamic: 0.01,
            g: 9.81,
            l_a: 5e-3,
            direct_margin: 1.15,
            idle_rpm: 30.0,
            engagement: Engagement::Impulsive,
            start: 1.0,
            stop: 20.0,
        }
    }

    /// The EMF and torque constant K_e = K_T = (U_N − I_N·R_a)/ω_N (V·s/rad).
    pub fn k(&self) -> f64 {
        (self.rated_voltage - self.rated_current * self.r_a) / rpm(self.rated_speed_rpm)
    }

    /// The vehicle's inertia at the motor shaft, J_v = M·r_w²/G² (eq. 4).
    pub fn j_v(&self) -> f64 {
        self.mass * self.wheel_radius.powi(2) / self.gear_ratio.powi(2)
    }

    /// The static resistance torque at the motor shaft, f_s·M·g·r_w/G (N·m).
    pub fn static_torque(&self) -> f64 {
        self.f_static * self.mass * self.g * self.wheel_radius / self.gear_ratio
    }

    /// The dynamic resistance torque at the motor shaft, f_r·M·g·r_w/G (N·m).
    pub fn dynamic_torque(&self) -> f64 {
        self.f_dynamic * self.mass * self.g * self.wheel_radius / self.gear_ratio
    }

    /// The motor's rated torque K·I_N (N·m).
    pub fn rated_torque(&self) -> f64 {
        self.k() * self.rated_current
    }

    /// The direct start's armature voltage: `direct_margin·R_a·T_s/K` (V).
    pub fn direct_voltage(&self) -> f64 {
        self.direct_margin * self.r_a * self.static_torque() / self.k()
    }

    /// The armature voltage that makes the unloaded motor idle at `idle_rpm`: `K·ω₀` (the
    /// no-load speed of a lossless DC motor is set by its voltage).
    pub fn idle_voltage(&self, idle_rpm: f64) -> f64 {
        self.k() * rpm(idle_rpm)
    }

    /// Open: the clutch torque while synchronising, for the finite-engagement variant (N·m):
    /// twice the motor's rated torque, an ordinary sizing of a clutch for the torque it must
    /// carry. At 30 r/min it synchronises in about 14 ms (eq. 10).
    pub fn engagement_torque(&self) -> f64 {
        2.0 * self.rated_torque()
    }
}

/// Table 2: the laboratory test rig (a separately excited driving motor with a flywheel;
/// a loading motor with a disc brake), and the open values.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// Driving motor rated voltage (V). Table 2.
    pub rated_voltage: f64,
    /// Driving motor rated current (A), the per-unit base of current (§5.2: 35 A). Table 2.
    pub rated_current: f64,
    /// Driving motor rated speed (r/min). Table 2.
    pub rated_speed_rpm: f64,
    /// Armature resistance (Ω). Table 2.
    pub r_a: f64,
    /// Field voltage U_f (V). Table 2.
    pub field_voltage: f64,
    /// Field current I_f (A). Table 2.
    pub field_current: f64,
    /// Driving motor inertia J_e (kg·m²). Table 2.
    pub j_e: f64,
    /// Loading motor inertia J_m (kg·m²). Table 2.
    pub j_m: f64,
    /// The steady load torque of the brake (N·m). Fig. 12: "steady-state load torque of 6 N m".
    pub steady_load: f64,
    /// Static resistance over the steady one. §5.2: "three times the value of the stable one".
    pub static_ratio: f64,
    /// The armature voltage limit (V). §5.2: "limited to 60 V".
    pub voltage_limit: f64,
    /// The share of the voltage limit whose no-load speed is the fixed idle speed, used for
    /// the direct start. §5.2: "15% of the restricted voltage".
    pub fixed_idle_share: f64,
    /// Open: armature inductance (H). 20 mH (τ_a ≈ 49 ms) is typical of a 110 V, 35 A
    /// laboratory DC machine.
    pub l_a: f64,
    /// Open: field inductance (H). Irrelevant to the results (the field is excited before
    /// the start and held at I_f); 10 H gives τ_f ≈ 60 ms.
    pub l_f: f64,
    /// Open: the flywheel on the driving side (kg·m²). The paper lists it in the clutch
    /// assembly without a value; 0.2 kg·m² is a small automotive flywheel.
    pub flywheel: f64,
    /// Open: the Stribeck speed of the brake's friction curve (rad/s): how fast the torque
    /// falls from its static to its steady value (§5.1 gives the shape, not the numbers).
    pub brake_stribeck_speed: f64,
    /// How the clutch engages: the paper's ideal clutch (the rig's pressure plate is released
    /// quickly, §5.1); the study also runs a finite engagement with
    /// [`Rig::engagement_torque`].
    pub engagement: Engagement,
    /// Open: when the start begins (s).
    pub start: f64,
    /// Open: the end of the starting period (s).
    pub stop: f64,
}

impl Rig {
    /// Table 2 with the open values chosen as documented on each field.
    pub fn table2() -> Rig {
        Rig {
            rated_voltage: 110.0,
            rated_current: 35.0,
            rated_speed_rpm: 750.0,
            r_a: 0.412,
            field_voltage: 220.0,
            field_current: 1.36,
            j_e: 0.5,
            j_m: 2.6,
            steady_load: 6.0,
            static_ratio: 3.0,
            voltage_limit: 60.0,
            fixed_idle_share: 0.15,
            l_a: 20e-3,
            l_f: 10.0,
            flywheel: 0.2,
            brake_stribeck_speed: 0.5,
            engagement: Engagement::Impulsive,
            start: 1.0,
            stop: 10.0,
        }
    }

    /// The driving motor's EMF constant at rated field (V·s/rad).
    pub fn k(&self) -> f64 {
        (self.rated_voltage - self.rated_current * self.r_a) / rpm(self.rated_speed_rpm)
    }

    /// The driving end's inertia: motor and flywheel (kg·m²).
    pub fn j_drive(&self) -> f64 {
        self.j_e + self.flywheel
    }

    /// The static resistance of the brake (N·m).
    pub fn static_load(&self) -> f64 {
        self.static_ratio * self.steady_load
    }

    /// The direct start's armature voltage: the one whose no-load speed is the fixed idle
    /// speed, `fixed_idle_share·voltage_limit` (§5.2).
    pub fn direct_voltage(&self) -> f64 {
        self.fixed_idle_share * self.voltage_limit
    }

    /// The armature voltage that makes the unloaded motor idle at `idle_rpm` (V).
    pub fn idle_voltage(&self, idle_rpm: f64) -> f64 {
        self.k() * rpm(idle_rpm)
    }

    /// The motor's rated torque K·I_N (N·m).
    pub fn rated_torque(&self) -> f64 {
        self.k() * self.rated_current
    }

    /// Open: the clutch torque while synchronising (N·m): twice the driving motor's rated
    /// torque, as for the vehicle.
    pub fn engagement_torque(&self) -> f64 {
        2.0 * self.rated_torque()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_values_follow_the_tables() {
        let v = Vehicle::table1();
        // K = (60 − 56·0.05)/(540·π/30) = 57.2/56.549
        assert!((v.k() - 57.2 / (540.0 * PI / 30.0)).abs() < 1e-12);
        assert_eq!(v.j_v(), 90.0);
        assert!((v.static_torque() - 88.29).abs() < 1e-9);
        assert!((v.dynamic_torque() - 29.43).abs() < 1e-9);
        let r = Rig::table2();
        assert!((r.k() - (110.0 - 35.0 * 0.412) / (750.0 * PI / 30.0)).abs() < 1e-12);
        assert_eq!(r.static_load(), 18.0);
        assert_eq!(r.direct_voltage(), 9.0);
        assert!((to_rpm(rpm(42.0)) - 42.0).abs() < 1e-12);
    }
}
