//! The numbers the paper leaves open and any realisation of its method needs: the cable-force
//! loop between the payload-level controllers and eq 53, the attitude loop's gains and the UKFs'
//! tuning. `docs/CABLE_LOOP.md` explains the loop and records the alternatives measured.

/// Gains of the loop that turns a desired cable force into the UAV's thrust-vector command
/// (eq 53 with the UAV's desired acceleration v'_d, which the paper leaves open).
///
/// The leader builds v'_d = `accel_ff_weight` a_c1_model + `align_kp` (e_d - e) - `align_kd` e',
/// with e_d = l F_d / |F_d| the offset of the UAV from its cable end at which the cable points
/// along the desired force, e the measured offset and e' the UAV's velocity relative to c1; in the
/// offset coordinate that is m e'' = (k_c + m `align_kp`)(e_d - e) - m `align_kd` e', so the force
/// settles at F_d. The follower, which cannot sense c2, compares force directions and damps
/// against its low-passed own velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableLoopGains {
    /// Leader: stiffness of the cable-alignment term [1/s^2].
    pub align_kp: f64,
    /// Leader: damping of the UAV's velocity relative to its cable end [1/s].
    pub align_kd: f64,
    /// Follower: stiffness of its force-direction alignment term [1/s^2].
    pub follower_align_kp: f64,
    /// Follower: damping against its low-passed own velocity [1/s].
    pub follower_align_kd: f64,
    /// Altitude PD holding each UAV at z_r + l [1/s^2].
    pub altitude_kp: f64,
    /// Altitude damping [1/s].
    pub altitude_kd: f64,
    /// Time constant of the follower's low-passed own velocity, its stand-in for the velocity of
    /// c2 that it cannot sense \[s\].
    pub follower_velocity_tau: f64,
    /// Weight of the leader's model feed-forward a_c1_model, the acceleration of c1 that the
    /// desired force would give the rigid bar (eqs 28-29); 0 disables it. UKF 2's own a_c1 is not
    /// used: its 3 rad/s bandwidth makes it a lagging positive feedback.
    pub accel_ff_weight: f64,
    /// Weight of UKF 2's F_F estimate inside a_c1_model (0: the leader's own force only). F_F is
    /// computed as m_p a_p - F_L (eq 34), so it echoes UKF 1's lagging F_L.
    pub ff_follower: f64,
    /// Leader's measured offset e: blend in [0, 1] between UKF 2's p_L - p_c1 (0) and
    /// l F^_L / |F^_L| from UKF 1 (1), the same quantity before UKF 2's smoothing.
    pub offset_source: f64,
    /// Leader: weight of the desired acceleration of c1 (from v_d, w_d and their derivatives).
    pub track_ff: f64,
    /// Leader: gain on the error between the velocity c1 should have and the UAV's own [1/s].
    pub track_kv: f64,
    /// Leader: low-pass time constant of UKF 2's F_Fy before the feed-forward of eq 43 \[s\].
    pub ff_follower_tau: f64,
}

impl Default for CableLoopGains {
    /// The loop hand-tuned for the paper's published gains (`docs/CABLE_LOOP.md`).
    fn default() -> Self {
        Self {
            align_kp: 6.0,
            align_kd: 14.0,
            follower_align_kp: 3.0,
            follower_align_kd: 3.0,
            altitude_kp: 6.0,
            altitude_kd: 4.0,
            follower_velocity_tau: 0.5,
            accel_ff_weight: 0.0,
            ff_follower: 1.0,
            offset_source: 0.0,
            track_ff: 0.0,
            track_kv: 0.0,
            ff_follower_tau: 3.0,
        }
    }
}

/// Roll and pitch gains of the geometric attitude loop (eqs 54-55): k_R = J w_n^2 and
/// k_W = 2 zeta w_n J per axis; yaw keeps [`crate::geometric::GeometricGains::default`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeGains {
    /// Natural frequency [rad/s].
    pub wn: f64,
    /// Damping ratio.
    pub zeta: f64,
    /// Feed-forward of the desired body rate from R_d's finite difference. The outer loop changes
    /// the thrust-vector command in 10 ms steps, so the finite difference turns each step into a
    /// rate spike.
    pub rate_ff: bool,
}

impl Default for AttitudeGains {
    fn default() -> Self {
        Self {
            wn: 20.0,
            zeta: 0.71,
            rate_ff: false,
        }
    }
}

/// Tuning of the three UKFs (sec. IV), which the paper does not give.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UkfTuning {
    /// Force random walk of leader UKF 1 and the follower UKF [N/sqrt(s)].
    pub force_process: f64,
    /// Velocity process noise of leader UKF 1 and the follower UKF [m/s/sqrt(s)].
    pub uav_velocity_process: f64,
    /// UKF 2 position process noise [m/sqrt(s)].
    pub p1_position_process: f64,
    /// UKF 2 velocity process noise [m/s/sqrt(s)].
    pub p1_velocity_process: f64,
    /// UKF 2 acceleration random walk [m/s^2/sqrt(s)].
    pub p1_accel_process: f64,
    /// UKF 2 low-pass time constant of the payload rate w \[s\].
    pub p1_rate_tau: f64,
    /// UKF 2 low-pass time constant of w' \[s\].
    pub p1_rate_dot_tau: f64,
    /// Feed the UKFs (the process input T of eq 30) the thrust of the UAV's own model of its
    /// motors (`tandemlift_env::rotor::Motors`, driven by the rotor commands the stack itself
    /// sends) instead of the commanded thrust, which leads the real one by the motor lag and
    /// ignores saturation.
    pub motor_model: bool,
}

impl Default for UkfTuning {
    fn default() -> Self {
        Self {
            force_process: 0.3,
            uav_velocity_process: 0.1,
            p1_position_process: 0.01,
            p1_velocity_process: 0.05,
            p1_accel_process: 0.3,
            p1_rate_tau: 0.03,
            p1_rate_dot_tau: 0.1,
            motor_model: false,
        }
    }
}

/// Everything a stack is tuned with beyond the paper's own gains.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StackTuning {
    pub cable_loop: CableLoopGains,
    pub attitude: AttitudeGains,
    pub ukf: UkfTuning,
}
