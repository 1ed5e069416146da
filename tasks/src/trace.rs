//! The recorded signals of a closed-loop run: every signal of the paper's figures, one row per
//! recorded instant. Forces are in the true payload frame (x^B, y^B) unless named otherwise.

/// Declares the trace row once; the column names, the row struct and its values follow from it.
macro_rules! trace_row {
    ($($(#[doc = $doc:literal])* $name:ident),* $(,)?) => {
        /// One recorded instant of a run.
        #[derive(Debug, Clone, Copy, Default, PartialEq)]
        #[allow(non_snake_case)] // F_L, F_F keep the paper's capitals
        pub struct TraceRow {
            $($(#[doc = $doc])* pub $name: f64,)*
        }

        /// Column names, in the order of [`TraceRow::values`].
        pub const COLUMNS: &[&str] = &[$(stringify!($name)),*];

        impl TraceRow {
            /// The row's values in the order of [`COLUMNS`].
            pub fn values(&self) -> Vec<f64> {
                vec![$(self.$name),*]
            }
        }
    };
}

trace_row! {
    /// Simulation time \[s\].
    t,
    /// Reference of c2 \[m\].
    ref_x, ref_y,
    /// True position of c2 \[m\].
    c2_x, c2_y,
    /// Tracking errors in the payload frame (eqs 6-7) from ground truth [m, m, rad].
    x_e, y_e, theta_e,
    /// eta1 = v_d - v [m/s], eta2 = w_d - w [rad/s], with v and w true.
    eta1, eta2,
    /// Longitudinal payload speed v (eq 39), true and the leader UKF 2's estimate, and v_d \[m/s\].
    v, v_hat, v_d,
    /// Payload yaw rate, true and estimated, and w_d \[rad/s\].
    w, w_hat, w_d,
    /// Payload yaw and reference yaw \[rad\].
    theta, theta_r,
    /// Leader's desired force on the payload (after bounds) and the actual cable force \[N\].
    FL_x_des, FL_y_des, FL_x, FL_y,
    /// True follower cable force on the payload \[N\].
    FF_x, FF_y,
    /// Follower UKF's estimate of its cable force, in the true payload frame \[N\].
    FF_x_hat, FF_y_hat,
    /// Leader UKF 2's estimate of the follower's force, in the true payload frame \[N\].
    leader_FF_x_hat, leader_FF_y_hat,
    /// Follower's commanded force in its own estimate of the payload frame \[N\].
    FF_x_cmd, FF_y_cmd,
    /// Follower trigger signal: 1 while the force-following mode is enabled (eqs 45-48).
    trigger,
    /// True transverse velocity of c2 in the payload frame \[m/s\].
    v_c2y,
    /// Cable tensions \[N\].
    tension_L, tension_F,
    /// Heights of the UAVs and of c2 \[m\].
    z_L, z_F, z_c2,
    /// Horizontal positions of the UAVs (their heights are z_L, z_F) \[m\].
    x_L, y_L, x_F, y_F,
    /// True position of c1 \[m\].
    c1_x, c1_y, z_c1,
    /// Attitudes of the UAVs, unit quaternions from body to world frame (w, x, y, z).
    qw_L, qx_L, qy_L, qz_L, qw_F, qx_F, qy_F, qz_F,
    /// Rotor speeds of the UAVs, rotors numbered as in env/src/rotor.rs \[rad/s\].
    rotor0_L, rotor1_L, rotor2_L, rotor3_L, rotor0_F, rotor1_F, rotor2_F, rotor3_F,
}

/// A run's trace: rows in time order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    pub rows: Vec<TraceRow>,
}

impl Trace {
    /// One column by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let idx = COLUMNS.iter().position(|c| *c == name)?;
        Some(self.rows.iter().map(|r| r.values()[idx]).collect())
    }

    /// Every column, in the order of [`COLUMNS`].
    pub fn columns(&self) -> Vec<(&'static str, Vec<f64>)> {
        let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(self.rows.len()); COLUMNS.len()];
        for row in &self.rows {
            for (c, v) in cols.iter_mut().zip(row.values()) {
                c.push(v);
            }
        }
        COLUMNS.iter().copied().zip(cols).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_follow_the_row() {
        let mut t = Trace::default();
        t.rows.push(TraceRow {
            t: 1.0,
            x_e: 2.0,
            ..Default::default()
        });
        assert_eq!(COLUMNS[0], "t");
        assert_eq!(t.column("x_e"), Some(vec![2.0]));
        assert_eq!(t.columns().len(), COLUMNS.len());
        assert!(t.column("nope").is_none());
    }
}
