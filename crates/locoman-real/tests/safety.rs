//! The safety layer against a robot whose readings we set: a NaN or infinite reading trips it to
//! damping (a comparison with a limit is false for NaN, so without this check a NaN velocity or
//! torque would pass the velocity and power checks).

use locoman_model::assets;
use locoman_real::{SafetyConfig, SafetyLayer, Trip};
use locoman_robot::{JointCommand, Robot, RobotCommand, RobotError, SensorReadings};

type Spoil = fn(&mut SensorReadings);

/// A robot that stands still with the readings it is given, spoils them on its 11th step, and
/// remembers the last command.
struct Still {
    readings: SensorReadings,
    last: Option<RobotCommand>,
    steps: u32,
    spoil: Spoil,
}

impl Robot for Still {
    fn joint_count(&self) -> usize {
        self.readings.q.len()
    }
    fn control_dt(&self) -> f64 {
        0.002
    }
    fn read(&self) -> &SensorReadings {
        &self.readings
    }
    fn write(&mut self, command: &RobotCommand) -> Result<(), RobotError> {
        self.last = Some(command.clone());
        Ok(())
    }
    fn step(&mut self) -> Result<(), RobotError> {
        self.readings.time += 0.002;
        self.steps += 1;
        if self.steps == 11 {
            (self.spoil)(&mut self.readings);
        }
        Ok(())
    }
}

fn standing_layer(spoil: Spoil) -> (SafetyLayer<Still>, RobotCommand) {
    let model = assets::locoman();
    let q = assets::standing_joint_angles(&model);
    let n = q.len();
    let mut readings = SensorReadings {
        q: q.clone(),
        dq: vec![0.0; n],
        tau: vec![0.5; n],
        ..SensorReadings::default()
    };
    readings.imu.orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
    readings.imu.accelerometer_b = [0.0, 0.0, 9.81];
    let robot = Still {
        readings,
        last: None,
        steps: 0,
        spoil,
    };
    let hold = RobotCommand {
        joints: q
            .iter()
            .map(|&q_des| JointCommand {
                q_des,
                kp: 20.0,
                kd: 1.0,
                ..JointCommand::default()
            })
            .collect(),
        gripper_jaws: [0.02; 2],
    };
    (
        SafetyLayer::new(robot, &model, SafetyConfig::default()),
        hold,
    )
}

#[test]
fn a_non_finite_reading_trips_to_damping() {
    let cases: [(&str, Spoil); 5] = [
        ("velocity", |r| r.dq[2] = f64::NAN),
        ("torque", |r| r.tau[0] = f64::NAN),
        ("position", |r| r.q[5] = f64::INFINITY),
        ("IMU orientation", |r| r.imu.orientation_xyzw[3] = f64::NAN),
        ("IMU gyro", |r| r.imu.gyro_b[1] = f64::NEG_INFINITY),
    ];
    for (name, spoil) in cases {
        let (mut safe, hold) = standing_layer(spoil);
        for _ in 0..10 {
            safe.write(&hold).unwrap();
            safe.step().unwrap();
        }
        assert_eq!(safe.tripped(), None, "{name}: healthy readings pass");
        safe.write(&hold).unwrap();
        safe.step().unwrap();
        match safe.tripped() {
            Some(Trip::NotFinite { what, .. }) => assert!(what.contains(name), "{name}: {what}"),
            other => panic!("{name}: expected a non-finite trip, got {other:?}"),
        }
        // The next tick sends damping: no position gain on any joint.
        safe.write(&hold).unwrap();
        safe.step().unwrap();
        let sent = safe.inner().last.clone().unwrap();
        assert!(sent.joints.iter().all(|j| j.kp == 0.0), "{name}: damping");
    }
}
