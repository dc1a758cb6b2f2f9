//! Pure control library for astron: the fuzzy-potential path follower, gaze control, velocity
//! and acceleration limits, and the safety stop.
//!
//! The key decision: every controller is a plain struct whose `step()` takes borrowed slices
//! and small `Copy` values (a [`scan::LaserScan`] view, a [`math::Pose2`], a [`time::Stamp`])
//! and returns a small `Copy` value, so the runtime's fixed-rate loop can call it without
//! allocating, locking or reading a clock. The runtime wires the pieces in this order each tick:
//!
//! 1. [`safety::InputFreshness`]: stop if the scan or pose is too old;
//! 2. [`follower::FuzzyPotentialFollower`]: subgoal, fuzzy heading choice, speed within the
//!    hard limits ([`limits::VelocityLimiter`]); reports `Following`, `Arrived` or
//!    `Stuck { subgoal }` (the re-plan trigger);
//! 3. [`safety::SafetyStop`]: stop if a scan point is in the footprint swept ahead;
//! 4. [`gaze::GazeController`] towards [`gaze::gaze_point`] (eq. 4.13), independently.
//!
//! ```
//! use controllers::follower::{FollowerInput, FollowerParams, FollowerStatus, FuzzyPotentialFollower};
//! use controllers::limits::VelocityCommand;
//! use controllers::math::{Pose2, Vec2};
//! use controllers::safety::{SafetyStop, SafetyStopParams};
//! use controllers::scan::LaserScan;
//! use controllers::time::Stamp;
//!
//! let mut follower = FuzzyPotentialFollower::new(FollowerParams::default());
//! follower.set_path(&[Vec2::new(0.0, 0.0), Vec2::new(3.0, 0.0)], None).unwrap();
//! let stop = SafetyStop::new(SafetyStopParams::default());
//!
//! // An empty room: every beam of a 270° scan sees a wall 4 m away.
//! let ranges = [4.0f32; 1081];
//! let scan = LaserScan {
//!     angle_min: -135f64.to_radians(),
//!     angle_increment: 0.25f64.to_radians(),
//!     range_min: 0.05,
//!     range_max: 30.0,
//!     ranges: &ranges,
//! };
//! let output = follower
//!     .step(&FollowerInput {
//!         now: Stamp::from_secs_f64(0.0),
//!         pose_map_robot: Pose2::new(0.0, 0.0, 0.0),
//!         velocity: VelocityCommand::ZERO,
//!         scan,
//!         known_obstacles_map: &[],
//!     })
//!     .unwrap();
//! assert_eq!(output.status, FollowerStatus::Following);
//! let (command, reason) = stop.apply(&scan, output.command);
//! assert!(reason.is_none() && command.vx > 0.0 && command.wz.abs() < 1e-9);
//! ```
//!
//! Invariants:
//! - pure: no threads, no clocks, no files, no I/O; time is an argument;
//! - `step()` (follower, gaze, limiter, safety checks) does not allocate; a counting-allocator
//!   test (`tests/zero_alloc.rs`) proves it;
//! - deterministic: the same inputs give the same outputs bit for bit; ties between headings
//!   are broken by a documented rule ([`follower`]);
//! - every command the follower returns is finite and within [`limits::VelocityLimits`];
//!   non-finite inputs give a typed error or are skipped and counted, never NaN;
//! - this crate depends on no other crate of the workspace (DESIGN.md §1).
#![forbid(unsafe_code)]

/// The fuzzy-potential path follower (§2.5.2, §4.6.4).
pub mod follower;
/// Gaze point (eq. 4.13) and proportional pan control.
pub mod gaze;
/// Velocity commands and hard velocity and acceleration limits.
pub mod limits;
/// Own planar math: `Vec2`, `Pose2`, angle wrapping.
pub mod math;
/// Fuzzy memberships over candidate headings: free distances, goal and obstacle shapes.
pub mod membership;
/// Safety stop (footprint sweep) and stale-input stop.
pub mod safety;
/// Borrowed laser scan view.
pub mod scan;
/// Monotonic stamps.
pub mod time;
