//! The multimodal potential field (MPF, the dissertation's chapter 4): where a robot should
//! stand to recognise and serve people, and how it gets there.
//!
//! The key decision: the camera and the microphone characteristics ([`sensing`]), weighted by
//! each person's current recognition reliability and the task's voice importance, make one
//! field with the obstacle potential ([`field`]); the destination is the field's minimum
//! ([`destination`]) and the path a grid A* whose step cost prefers low potential ([`astar`]).
//! A tick re-plans at 10 Hz as reliabilities rise, decay, and people arrive or leave
//! ([`approach::ApproachPlanner`]).
//!
//! Two formulas are **not** used as printed (DESIGN.md §7), and the replacements are documented
//! where they live: the image characteristic eq. 4.3 ([`sensing`]) and the A* step cost
//! ([`astar`]).
//!
//! ```
//! use planner::geometry::{Aabb, Point, Pose};
//! use planner::mpf::approach::{ApproachParams, ApproachPlanner};
//! use planner::mpf::field::PersonEstimate;
//! use planner::mpf::sensing::SensingModel;
//!
//! let map = Aabb { min: Point::new(0.0, 0.0), max: Point::new(6.0, 4.0) };
//! let mut planner =
//!     ApproachPlanner::new(&map, &[], 0.22, ApproachParams::default(), SensingModel::default()).unwrap();
//! // One person at (4, 2) facing −x; serving drinks (w_S 0.1): the camera matters.
//! let person = PersonEstimate { pose_map_person: Pose::new(4.0, 2.0, std::f64::consts::PI), reliability: 0.8 };
//! let plan = planner.plan(&[person], 0.1, Point::new(0.5, 2.0)).unwrap();
//! let distance = (plan.destination - person.pose_map_person.position).norm();
//! assert!((distance - 1.1).abs() < 0.1); // in front of them, at about 1.1 m
//! assert_eq!(planner.path()[0], Point::new(0.5, 2.0));
//! ```
//!
//! Invariants:
//! - pure and deterministic: the same inputs give the same field, destination and path bit for
//!   bit (ties broken by distance to the robot, then by cell index; the field's atan2 is a
//!   polynomial, not the platform's libm);
//! - after the first tick, [`approach::ApproachPlanner::plan`] does not allocate (a
//!   counting-allocator test proves it);
//! - bad input gets a typed error, never NaN or a panic: non-finite people or reliabilities
//!   outside [0, 1] are refused, a robot outside the grid is
//!   [`approach::ApproachError::RobotOutsideGrid`].

/// One planning tick: field update, destination, path (§4.6).
pub mod approach;
/// 8-connected grid A* with a non-negative potential-weighted step cost.
pub mod astar;
/// The destination: the field's minimum, or the free place nearest the target table.
pub mod destination;
/// Expressions in `d` and `theta` (action models, replacement characteristics).
pub mod expression;
/// Obstacle, image and voice potentials and the multi-person field (eq. 4.5–4.11).
pub mod field;
/// The gaze point (eq. 4.13).
pub mod gaze;
/// The regular grid of the field and the path search.
pub mod grid;
/// Action positions from an action model's field: local minima below a threshold (§4.7.3).
pub mod handover;
/// Image and voice sensing characteristics (eq. 4.3, 4.4).
pub mod sensing;

/// Tests' reproducible numbers: a uniform sequence in [0, 1) from `seed` (xorshift64).
#[cfg(test)]
pub(crate) fn uniform_sequence(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed | 1;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}
