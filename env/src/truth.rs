//! Ground truth of the plant. Tests, rewards and metrics read it; controllers and observations
//! must not (they see `crate::measurements` only).

use nalgebra::{UnitQuaternion, Vector3};

/// Which UAV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UavId {
    Leader = 0,
    Follower = 1,
}

impl UavId {
    pub const BOTH: [UavId; 2] = [UavId::Leader, UavId::Follower];
    pub fn index(self) -> usize {
        self as usize
    }
    pub fn name(self) -> &'static str {
        match self {
            UavId::Leader => "leader",
            UavId::Follower => "follower",
        }
    }
}

/// Which rigid body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BodyId {
    Leader,
    Follower,
    Payload,
}

impl From<UavId> for BodyId {
    fn from(u: UavId) -> Self {
        match u {
            UavId::Leader => BodyId::Leader,
            UavId::Follower => BodyId::Follower,
        }
    }
}

/// Kinematic state of one rigid body, all vectors in the world frame, at its centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    pub position: Vector3<f64>,
    /// Body-to-world rotation.
    pub orientation: UnitQuaternion<f64>,
    pub velocity: Vector3<f64>,
    /// Angular velocity in the world frame [rad/s].
    pub angular_velocity: Vector3<f64>,
    /// Linear acceleration over the last physics step (finite difference) [m/s^2].
    pub acceleration: Vector3<f64>,
}

impl BodyState {
    /// Angular velocity in the body frame [rad/s].
    pub fn body_rates(&self) -> Vector3<f64> {
        self.orientation
            .inverse_transform_vector(&self.angular_velocity)
    }

    /// Specific force in the body frame, R^T (a - g), as an ideal accelerometer reports it.
    pub fn specific_force(&self, gravity: f64) -> Vector3<f64> {
        self.orientation
            .inverse_transform_vector(&(self.acceleration + Vector3::new(0.0, 0.0, gravity)))
    }
}

/// One cable: its pull on the payload and whether it is slack.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableState {
    /// Force the cable exerts on the payload end, world frame [N] (F_L or F_F of the paper).
    pub force_on_payload: Vector3<f64>,
    /// Tension magnitude [N], never negative.
    pub tension: f64,
    /// The cable carries no tension (its ends are closer than its length).
    pub slack: bool,
    /// Current distance between the cable's ends [m].
    pub span: f64,
}

/// Complete ground truth at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTruth {
    pub time: f64,
    pub leader: BodyState,
    pub follower: BodyState,
    pub payload: BodyState,
    /// Leader-end point c1 of the bar, world frame.
    pub c1_position: Vector3<f64>,
    pub c1_velocity: Vector3<f64>,
    /// Follower-end point c2 of the bar, world frame.
    pub c2_position: Vector3<f64>,
    pub c2_velocity: Vector3<f64>,
    pub leader_cable: CableState,
    pub follower_cable: CableState,
    /// Actual rotor speeds [rad/s], indexed by `UavId::index()`.
    pub rotor_speeds: [[f64; 4]; 2],
    /// A body touched the ground plane.
    pub crashed: bool,
}

impl GroundTruth {
    pub fn uav(&self, id: UavId) -> &BodyState {
        match id {
            UavId::Leader => &self.leader,
            UavId::Follower => &self.follower,
        }
    }

    pub fn cable(&self, id: UavId) -> &CableState {
        match id {
            UavId::Leader => &self.leader_cable,
            UavId::Follower => &self.follower_cable,
        }
    }

    /// Payload yaw theta: angle of x^B (from c2 to c1) from the world X axis (eq 3).
    pub fn payload_yaw(&self) -> f64 {
        let d = self.c1_position - self.c2_position;
        d.y.atan2(d.x)
    }

    /// Payload yaw rate w [rad/s].
    pub fn payload_yaw_rate(&self) -> f64 {
        self.payload.angular_velocity.z
    }

    /// Rotation from the payload's planar frame (yaw only, Assumption 2) to the world.
    pub fn payload_planar_rotation(&self) -> nalgebra::Rotation3<f64> {
        nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), self.payload_yaw())
    }
}
