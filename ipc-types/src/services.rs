//! The names of every iceoryx2 service of one robot, defined once here (docs/rules.md, "IPC").
//!
//! Each name carries a publish-subscribe service with the payload listed in [`ServiceNames::all`]
//! and an event service of the same name that wakes its subscribers' WaitSets. Names are
//! `ap/<robot>/<part>/<topic>`; a robot name is letters, digits, `-` and `_`.

use crate::common::Resource;

/// Why a robot name cannot be used in service names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RobotNameError(pub String);

impl std::fmt::Display for RobotNameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "robot name `{}` must be 1 to 32 letters, digits, `-` or `_`",
            self.0
        )
    }
}

impl std::error::Error for RobotNameError {}

/// One publish-subscribe service and what it carries.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceSpec {
    pub name: String,
    /// The payload type (`[u8]` slices name their header type with `+ [u8]`).
    pub payload: &'static str,
}

/// Service names of one robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    prefix: String,
}

macro_rules! names {
    ($( $(#[$m:meta])* $fn:ident => $path:literal : $payload:literal ),* $(,)?) => {
        impl ServiceNames {
            $( $(#[$m])* pub fn $fn(&self) -> String { format!("{}/{}", self.prefix, $path) } )*

            fn robot_services(&self) -> Vec<ServiceSpec> {
                vec![$( ServiceSpec { name: self.$fn(), payload: $payload } ),*]
            }
        }
    };
}

macro_rules! resource_names {
    ($( $(#[$m:meta])* $fn:ident => $path:literal : $payload:literal ),* $(,)?) => {
        impl ServiceNames {
            $( $(#[$m])* pub fn $fn(&self, r: Resource) -> String {
                format!("{}/{}/{}", self.prefix, r.as_str(), $path)
            } )*

            fn resource_services(&self, r: Resource) -> Vec<ServiceSpec> {
                vec![$( ServiceSpec { name: self.$fn(r), payload: $payload } ),*]
            }
        }
    };
}

names! {
    /// The simulator's clock.
    clock => "sim/clock": "SimClock",
    laser => "sim/laser": "LaserScan",
    body => "sim/body": "BodyState",
    /// The simulator's ground truth (tests and benchmarks only).
    truth => "sim/truth": "SimTruth",
    /// Velocity commands from base-control to the drive.
    drive => "sim/drive": "DriveCommand",
    ptu_joint_command => "sim/ptu_joints/command": "PtuJointCommand",
    ptu_joint_state => "sim/ptu_joints/state": "PtuJointState",
    /// Raw camera pictures from the simulator (or the camera driver).
    camera => "sim/camera": "ImageHeader + [u8]",
    base_state => "base/state": "BaseState",
    base_command => "base/command": "BaseCommand",
    arm_joint_command => "sim/arm_joints/command": "ArmJointCommand",
    arm_joint_state => "sim/arm_joints/state": "ArmJointState",
    arm_state => "arm/state": "ArmState",
    arm_command => "arm/command": "ArmCommand",
    ptu_state => "ptu/state": "PtuState",
    ptu_command => "ptu/command": "PtuCommand",
    /// Pictures ptu-control took on command.
    ptu_image => "ptu/image": "ImageHeader + [u8]",
    el_command => "el/command": "ElCommandHeader + [u8]",
    el_event => "el/event": "ElEvent",
    /// Every EL instance with its owners, encoded by the codec (`listing::ElListing`).
    el_listing => "el/listing": "PoolListingHeader + [u8]",
    wm_observation => "world/observation": "WmObservation",
    wm_command => "world/command": "WmCommand",
    wm_reply => "world/reply": "WmReply",
    wm_change => "world/change": "WmChange",
    wm_snapshot => "world/snapshot": "WmSnapshotHeader + [WmObject]",
    wm_texture => "world/texture": "TextureHeader + [u8]",
    /// Pictures kept for stitching, sent back on `SendPictures`.
    wm_picture => "world/picture": "TextureHeader + [u8]",
    /// Commands to the launcher (restart, stop, start a service) and its answers.
    launch_command => "launch/command": "LaunchCommand",
    launch_reply => "launch/reply": "LaunchReply",
    /// Every supervised service with its state, encoded by the codec (`launch::ServiceListing`).
    launch_status => "launch/status": "PoolListingHeader + [u8]",
    /// What the robot said (`greet`), to whom.
    speech => "robot/speech": "Utterance",
    /// Every process announces its life here when it is ready (and when it stops).
    presence => "robot/presence": "Presence",
    /// What the bridge to other hosts carries and refuses (ap-bridge).
    bridge_status => "bridge/status": "BridgeStatus",
}

resource_names! {
    /// Reservation cost requests to the Resource's HAL.
    cost_request => "cost/request": "CostRequestHeader + [CostTarget]",
    cost_reply => "cost/reply": "CostReplyHeader + [CostEstimate]",
    /// The EL host's answers to this pool's EL commands (a channel per pool: an answer wakes
    /// only the pool it is for).
    el_reply => "el/reply": "ElReply",
    pool_command => "pool/command": "PoolCommand",
    pool_reply => "pool/reply": "PoolReply",
    pool_status => "pool/status": "PoolStatus",
    pool_listing => "pool/listing": "PoolListingHeader + [u8]",
    exec_run => "exec/run": "RunHeader + [u8]",
    exec_control => "exec/control": "Control",
    exec_progress => "exec/progress": "Progress",
    exec_result => "exec/result": "RunResult",
    /// The executor's run in progress and its life (a state topic).
    exec_status => "exec/status": "ExecStatus",
}

impl ServiceNames {
    pub fn new(robot: &str) -> Result<Self, RobotNameError> {
        let ok = !robot.is_empty()
            && robot.len() <= 32
            && robot
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok {
            return Err(RobotNameError(robot.to_string()));
        }
        Ok(Self {
            prefix: format!("ap/{robot}"),
        })
    }

    /// The robot these are the names of.
    pub fn robot(&self) -> &str {
        self.prefix.strip_prefix("ap/").unwrap_or(&self.prefix)
    }

    /// An event service inside one pool process: its state writer thread tells its main thread
    /// that a generation is on disk. The pool creates it itself; nothing else opens it.
    pub fn pool_persisted(&self, r: Resource) -> String {
        format!("{}/{}/pool/persisted", self.prefix, r.as_str())
    }

    /// Every service of a robot with these Resources: what the launcher creates before it
    /// spawns anything.
    pub fn all(&self, resources: &[Resource]) -> Vec<ServiceSpec> {
        let mut out = self.robot_services();
        for r in resources {
            out.extend(self.resource_services(*r));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_prefixed_with_the_robot_and_resource() {
        let n = ServiceNames::new("rolloottori").expect("valid");
        assert_eq!(n.base_state(), "ap/rolloottori/base/state");
        assert_eq!(
            n.pool_command(Resource::new("ptu").expect("a name")),
            "ap/rolloottori/ptu/pool/command"
        );
    }

    #[test]
    fn every_service_name_is_unique() {
        let resources = crate::resources::Resources::default().names();
        let all = ServiceNames::new("mary").expect("valid").all(&resources);
        let mut names: Vec<&str> = all.iter().map(|s| s.name.as_str()).collect();
        names.sort_unstable();
        let n = names.len();
        names.dedup();
        assert_eq!(names.len(), n);
        assert_eq!(n, 33 + 12 * resources.len());
    }

    #[test]
    fn robot_names_that_would_break_paths_are_refused() {
        for bad in ["", "a/b", "..", "robot name", &"x".repeat(33)] {
            assert!(ServiceNames::new(bad).is_err(), "{bad}");
        }
    }
}
