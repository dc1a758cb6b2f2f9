//! Closed-loop simulation of the base: the controllers crate's follower, freshness check and
//! safety stop driving a unicycle base in a scenario's world, with a laser simulated by ray
//! casting (parry2d-f64) against the scenario's shapes and against obstacles the planner does
//! not know.
//!
//! - [`world`]: the simulated world (known and unknown obstacles, appearing and moving), ray
//!   casting and clearance; the one boundary to parry and to the planner's geometry types;
//! - [`laser`]: beams, range limits, seeded Gaussian range noise;
//! - [`kinematics`]: exact unicycle integration over the step `dt`;
//! - [`closed_loop`]: the tick (sensors → freshness → follower → safety → base), stale-input
//!   windows, the `Stuck` re-plan hook, the record of every tick and its metrics;
//! - [`replan`]: a grid A* re-planner for the hook;
//! - [`plan`]: the movement segments of the planner's best plan;
//! - [`fixture`]: `fixtures/sim/*.json`, a scenario plus unknown obstacles, stale windows, noise;
//! - [`run`]: a plan's segments followed one after the other, with the re-plan hook.
//!
//! Deterministic: the same fixture, configuration and seed give the same record bit for bit
//! (no clock is read; time is the tick count times `dt`).

/// The closed loop and its record.
pub mod closed_loop;
/// Simulation fixtures.
pub mod fixture;
/// Unicycle kinematics.
pub mod kinematics;
/// The simulated laser.
pub mod laser;
/// Seeded noise.
pub mod noise;
/// Movement segments of the planner's best plan.
pub mod plan;
/// Grid A* re-planner for the stuck hook.
pub mod replan;
/// Whole plan runs with the re-plan hook.
pub mod run;
/// The simulated world.
pub mod world;
