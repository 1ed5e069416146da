//! Sensor names, as scenario files spell them (dropout windows).

#[cfg(doc)]
use crate::measurements::UavMeasurements;
use crate::truth::UavId;
use serde::{Deserialize, Serialize};

/// A named sensor, as used by dropout windows (`leader.position`, ..., `payload_imu`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SensorId {
    #[serde(rename = "leader.position")]
    LeaderPosition,
    #[serde(rename = "leader.velocity")]
    LeaderVelocity,
    #[serde(rename = "leader.attitude")]
    LeaderAttitude,
    #[serde(rename = "leader.gyro")]
    LeaderGyro,
    #[serde(rename = "leader.accel")]
    LeaderAccel,
    #[serde(rename = "follower.position")]
    FollowerPosition,
    #[serde(rename = "follower.velocity")]
    FollowerVelocity,
    #[serde(rename = "follower.attitude")]
    FollowerAttitude,
    #[serde(rename = "follower.gyro")]
    FollowerGyro,
    #[serde(rename = "follower.accel")]
    FollowerAccel,
    #[serde(rename = "payload_imu")]
    PayloadImu,
}

/// The five sensors of one UAV, in the order of [`UavMeasurements`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UavSensorKind {
    Position = 0,
    Velocity = 1,
    Attitude = 2,
    Gyro = 3,
    Accel = 4,
}

impl UavSensorKind {
    pub const ALL: [UavSensorKind; 5] = [
        UavSensorKind::Position,
        UavSensorKind::Velocity,
        UavSensorKind::Attitude,
        UavSensorKind::Gyro,
        UavSensorKind::Accel,
    ];
}

impl SensorId {
    pub const ALL: [SensorId; 11] = [
        SensorId::LeaderPosition,
        SensorId::LeaderVelocity,
        SensorId::LeaderAttitude,
        SensorId::LeaderGyro,
        SensorId::LeaderAccel,
        SensorId::FollowerPosition,
        SensorId::FollowerVelocity,
        SensorId::FollowerAttitude,
        SensorId::FollowerGyro,
        SensorId::FollowerAccel,
        SensorId::PayloadImu,
    ];

    /// The sensor's name in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            SensorId::LeaderPosition => "leader.position",
            SensorId::LeaderVelocity => "leader.velocity",
            SensorId::LeaderAttitude => "leader.attitude",
            SensorId::LeaderGyro => "leader.gyro",
            SensorId::LeaderAccel => "leader.accel",
            SensorId::FollowerPosition => "follower.position",
            SensorId::FollowerVelocity => "follower.velocity",
            SensorId::FollowerAttitude => "follower.attitude",
            SensorId::FollowerGyro => "follower.gyro",
            SensorId::FollowerAccel => "follower.accel",
            SensorId::PayloadImu => "payload_imu",
        }
    }

    /// The id of one UAV sensor.
    pub fn of_uav(uav: UavId, kind: UavSensorKind) -> SensorId {
        let base = match uav {
            UavId::Leader => 0,
            UavId::Follower => 5,
        };
        SensorId::ALL[base + kind as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensor_ids_round_trip_their_names() {
        for id in SensorId::ALL {
            #[derive(Deserialize)]
            struct W {
                s: SensorId,
            }
            let w: W = toml::from_str(&format!("s = \"{}\"", id.name())).unwrap();
            assert_eq!(w.s, id);
        }
        assert_eq!(
            SensorId::of_uav(UavId::Follower, UavSensorKind::Gyro),
            SensorId::FollowerGyro
        );
    }
}
