//! Single foot and single gripper: one front leg lifted, its foot (position) or gripper (6D)
//! at its pose at mode entry plus the manipulation offset (world frame, approached at
//! [`OFFSET_RATES`](crate::commander::OFFSET_RATES)) or on the operator's path, the torso as
//! in stance around the mode's pose. Entry and exit run the switch tables of
//! [`crate::switchers`].

use super::shared::{offset_pose, Shared};
use super::{ModeCommander, Step};
use crate::directive::Directive;
use crate::fsm::Side;
use crate::planners::{SwitchPlanner, SwitchStart};
use crate::switchers::{self, leg_of, Manipulated};
use locoman_control::wbic::{PointTarget, WbcCommand};
use locoman_model::spatial::{Mat3, Vec3};

/// Where the mode's limb and torso are at home.
#[derive(Clone, Copy)]
struct ModePose {
    /// Torso pose of the mode (x y z roll pitch yaw, world).
    torso: [f64; 6],
    /// Torso height in stance before the entry, m (where the exit returns).
    stance_height: f64,
    /// The lifted foot's home (world, m).
    foot_home: Vec3,
    /// The gripper's home (world).
    gripper_home: (Vec3, Mat3),
}

/// The mode's phase.
enum Phase {
    /// Requested: the entry table starts from the pose of the next tick.
    Requested,
    /// A switch table runs (the entry, or the exit).
    Switching {
        planner: SwitchPlanner,
        pose: ModePose,
    },
    /// In the mode, the limb at home plus the offset.
    Holding(ModePose),
}

/// The single-foot / single-gripper commander.
pub(crate) struct SingleLimbMode {
    what: Manipulated,
    side: Side,
    phase: Phase,
}

impl SingleLimbMode {
    pub fn new(what: Manipulated, side: Side) -> Self {
        Self {
            what,
            side,
            phase: Phase::Requested,
        }
    }
}

impl ModeCommander for SingleLimbMode {
    /// Runs the entry table, then settles in the mode.
    fn enter(&mut self, shared: &mut Shared, q: &[f64], _v: &[f64], dt: f64) -> Step {
        let arms = shared.folded_arms(q);
        if let Phase::Requested = self.phase {
            let torso = shared.torso_pose6(q);
            let Some((feet, _, arm_q)) = shared.limbs_at(q) else {
                return Step::Aborted(Directive::WholeBody(shared.stance_command(q, dt, arms)));
            };
            let foot = feet[leg_of(self.side)];
            let start = SwitchStart { torso, foot, arm_q };
            self.phase = Phase::Switching {
                planner: SwitchPlanner::new(
                    start,
                    switchers::enter(self.what, self.side, torso, foot),
                ),
                pose: ModePose {
                    torso,
                    stance_height: torso[2],
                    foot_home: foot,
                    gripper_home: (Vec3::zeros(), Mat3::identity()),
                },
            };
        }
        let Phase::Switching { planner, pose } = &mut self.phase else {
            return shared.finished_in_stance(q, dt);
        };
        let sample = planner.step(dt);
        let mut pose = *pose;
        let cmd = shared.switch_command(q, self.side, &sample, arms);
        if sample.finished {
            let t = sample.torso[0];
            pose.torso = t;
            pose.foot_home = sample.foot[0];
            if let Some((_, grippers, _)) = shared.limbs_at(q) {
                pose.gripper_home = grippers[leg_of(self.side)];
            }
            self.phase = Phase::Holding(pose);
            shared.anchor_stance(Vec3::new(t[0], t[1], t[2]), t[5]);
            shared.reset_manipulation_offset();
            return Step::Finished(Directive::WholeBody(cmd));
        }
        Step::Running(Directive::WholeBody(cmd))
    }

    /// The torso as in stance around the mode's pose; the foot or gripper at its home plus the
    /// manipulation offset, or on the operator's path.
    fn tick(&mut self, shared: &mut Shared, q: &[f64], _v: &[f64], dt: f64) -> Directive {
        let arms = shared.folded_arms(q);
        let torso = shared.torso_target(q, dt);
        let Phase::Holding(m) = &self.phase else {
            return Directive::WholeBody(WbcCommand::stance(&torso, arms));
        };
        let (o, r) = (shared.manip_offset, shared.manip_rate);
        let side = self.side;
        let other_arm = arms[side.other().index()];
        let path = shared.manipulation_path.as_mut().map(|(path, t)| {
            *t += dt;
            path.sample(*t + path.span().0)
        });
        Directive::WholeBody(match (self.what, path) {
            (Manipulated::Foot, Some(p)) => WbcCommand::single_foot(&torso, side, p.position, arms),
            (Manipulated::Foot, None) => {
                let foot = PointTarget {
                    position: m.foot_home + Vec3::new(o.x, o.y, o.z),
                    velocity: Vec3::new(r.x, r.y, r.z),
                    acceleration: Vec3::zeros(),
                };
                WbcCommand::single_foot(&torso, side, foot, arms)
            }
            (Manipulated::Gripper, Some(p)) => {
                WbcCommand::single_gripper(&torso, side, &p, other_arm)
            }
            (Manipulated::Gripper, None) => {
                let gripper = offset_pose(m.gripper_home, o, r);
                WbcCommand::single_gripper(&torso, side, &gripper, other_arm)
            }
        })
    }

    /// Runs the exit table, then anchors stance where it ends.
    fn leave(&mut self, shared: &mut Shared, q: &[f64], _v: &[f64], dt: f64) -> Step {
        let arms = shared.folded_arms(q);
        if let Phase::Holding(pose) = self.phase {
            let torso_now = shared.torso_pose6(q);
            let Some((feet, _, arm_q)) = shared.limbs_at(q) else {
                return Step::Finished(Directive::WholeBody(shared.stance_command(q, dt, arms)));
            };
            let start = SwitchStart {
                torso: torso_now,
                foot: feet[leg_of(self.side)],
                arm_q,
            };
            let table = switchers::leave(
                self.what,
                self.side,
                torso_now,
                pose.torso,
                pose.stance_height,
                feet,
            );
            self.phase = Phase::Switching {
                planner: SwitchPlanner::new(start, table),
                pose,
            };
        }
        let Phase::Switching { planner, .. } = &mut self.phase else {
            return shared.finished_in_stance(q, dt);
        };
        let sample = planner.step(dt);
        let cmd = shared.switch_command(q, self.side, &sample, arms);
        if sample.finished {
            let t = sample.torso[0];
            shared.anchor_stance(Vec3::new(t[0], t[1], t[2]), t[5]);
            return Step::Finished(Directive::WholeBody(cmd));
        }
        Step::Running(Directive::WholeBody(cmd))
    }
}
