//! The registry of recorded topics: each topic of DESIGN.md §3 with its channel name and its
//! wire type's name.
//!
//! A leaf of `recording`: the codec ([`Payload::decode`](super::Payload::decode)) and the
//! schemas (`schema::shape`) dispatch on a topic; the topic knows neither.

use core::fmt;

/// One topic of DESIGN.md §3. A recording has one MCAP channel per topic, named by
/// [`Topic::name`] (without the `astron/<robot>/` service prefix, so a recording made on one
/// robot replays on another).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Topic {
    /// `perception/persons`: [`PersonsFrame`](crate::wire::PersonsFrame).
    Persons,
    /// `perception/scan`: [`ScanFrame`](crate::wire::ScanFrame).
    Scan,
    /// `localization/pose`: [`PoseFrame`](crate::wire::PoseFrame).
    Pose,
    /// `perception/objects`: [`ObjectsFrame`](crate::wire::ObjectsFrame).
    Objects,
    /// `base/cmd_vel`: [`CmdVel`](crate::wire::CmdVel).
    CmdVel,
    /// `base/odom`: [`Odometry`](crate::wire::Odometry).
    Odometry,
    /// `hri/request`: [`HriRequest`](crate::wire::HriRequest).
    HriRequest,
    /// `hri/result`: [`HriResult`](crate::wire::HriResult).
    HriResult,
    /// `camera/gaze`: [`Gaze`](crate::wire::Gaze).
    Gaze,
    /// `runtime/status`: [`RuntimeStatus`](crate::wire::RuntimeStatus).
    Status,
    /// `task/request`: [`TaskRequest`](crate::wire::TaskRequest).
    TaskRequest,
    /// `task/status`: [`TaskStatus`](crate::wire::TaskStatus).
    TaskStatus,
    /// `map`: [`MapFrame`](crate::wire::MapFrame).
    Map,
    /// `runtime/plan`: [`PlanPath`](crate::wire::PlanPath).
    Plan,
}

impl Topic {
    /// Number of topics.
    pub const COUNT: usize = 14;

    /// Every topic, in DESIGN.md §3 order (also the order of [`Topic::index`]).
    pub const ALL: [Topic; Topic::COUNT] = [
        Topic::Persons,
        Topic::Scan,
        Topic::Pose,
        Topic::Objects,
        Topic::CmdVel,
        Topic::Odometry,
        Topic::HriRequest,
        Topic::HriResult,
        Topic::Gaze,
        Topic::Status,
        Topic::TaskRequest,
        Topic::TaskStatus,
        Topic::Map,
        Topic::Plan,
    ];

    /// Position in [`Topic::ALL`], for per-topic arrays.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The topic name of DESIGN.md §3 (`perception/scan`), used as the MCAP channel topic.
    pub const fn name(self) -> &'static str {
        match self {
            Topic::Persons => "perception/persons",
            Topic::Scan => "perception/scan",
            Topic::Pose => "localization/pose",
            Topic::Objects => "perception/objects",
            Topic::CmdVel => "base/cmd_vel",
            Topic::Odometry => "base/odom",
            Topic::HriRequest => "hri/request",
            Topic::HriResult => "hri/result",
            Topic::Gaze => "camera/gaze",
            Topic::Status => "runtime/status",
            Topic::TaskRequest => "task/request",
            Topic::TaskStatus => "task/status",
            Topic::Map => "map",
            Topic::Plan => "runtime/plan",
        }
    }

    /// The wire type's versioned iceoryx2 type name (`astron.ScanFrame.v1`), used as the MCAP
    /// schema name. A reader accepts a channel only when its schema name is exactly this.
    /// (`runtime/status` records v1: the wire type's v2 adds only the frame names, which the
    /// recording's metadata holds.)
    pub const fn type_name(self) -> &'static str {
        match self {
            Topic::Persons => "astron.PersonsFrame.v1",
            Topic::Scan => "astron.ScanFrame.v1",
            Topic::Pose => "astron.PoseFrame.v1",
            Topic::Objects => "astron.ObjectsFrame.v1",
            Topic::CmdVel => "astron.CmdVel.v1",
            Topic::Odometry => "astron.Odometry.v1",
            Topic::HriRequest => "astron.HriRequest.v1",
            Topic::HriResult => "astron.HriResult.v1",
            Topic::Gaze => "astron.Gaze.v1",
            Topic::Status => "astron.RuntimeStatus.v1",
            Topic::TaskRequest => "astron.TaskRequest.v1",
            Topic::TaskStatus => "astron.TaskStatus.v1",
            Topic::Map => "astron.MapFrame.v1",
            Topic::Plan => "astron.PlanPath.v1",
        }
    }

    /// The topic named `name` (as [`Topic::name`] spells it).
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|topic| topic.name() == name)
    }
}

impl fmt::Display for Topic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{
        CmdVel, Gaze, HriRequest, HriResult, MapFrame, ObjectsFrame, Odometry, PersonsFrame, PlanPath,
        PoseFrame, RuntimeStatus, ScanFrame, TaskRequest, TaskStatus,
    };

    #[test]
    fn names_round_trip_and_indices_follow_all() {
        for (index, topic) in Topic::ALL.into_iter().enumerate() {
            assert_eq!(topic.index(), index);
            assert_eq!(Topic::from_name(topic.name()), Some(topic));
        }
        assert_eq!(Topic::from_name("perception/faces"), None);
    }

    /// The registry spells the type names out (calling `ZeroCopySend::type_name` is `unsafe`);
    /// this test keeps them equal to the names the wire types declare.
    #[test]
    #[allow(unsafe_code)]
    fn type_names_match_the_wire_types() {
        use iceoryx2::prelude::ZeroCopySend;
        fn name<T: ZeroCopySend>() -> &'static str {
            // SAFETY: `type_name` only returns the name given in `#[type_name(..)]`; its
            // safety contract is on implementors (same layout everywhere), not on callers.
            unsafe { <T as ZeroCopySend>::type_name() }
        }
        let declared = [
            name::<PersonsFrame>(),
            name::<ScanFrame>(),
            name::<PoseFrame>(),
            name::<ObjectsFrame>(),
            name::<CmdVel>(),
            name::<Odometry>(),
            name::<HriRequest>(),
            name::<HriResult>(),
            name::<Gaze>(),
            name::<RuntimeStatus>(),
            name::<TaskRequest>(),
            name::<TaskStatus>(),
            name::<MapFrame>(),
            name::<PlanPath>(),
        ];
        for (topic, declared) in Topic::ALL.into_iter().zip(declared) {
            // `RuntimeStatus` v2 added only the frame names, which a recording keeps in its
            // metadata: its record, and so the schema name, is v1's.
            let declared = match topic {
                Topic::Status => declared.replace(".v2", ".v1"),
                _ => declared.to_string(),
            };
            assert_eq!(topic.type_name(), declared, "{topic}");
        }
    }
}
