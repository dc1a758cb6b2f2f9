//! Test support of the runtime's closed-loop tests and the `closed_loop_report` example: a rig
//! that drives the runtime's own executor against the simulated world. Not part of the
//! product: nothing here ships in `astron`.
//!
//! - [`closed_loop`]: the rig — simulated laser and base, stale-input windows, the executor's
//!   ticks, the simulated executive for actions, the `Stuck` re-plan hook, the record of every
//!   tick and its metrics;
//! - [`replan`]: the hook's re-planner, the planner's grid A* (`planner::mpf::astar`);
//! - [`run`]: a scenario's task executed end to end, with the hook;
//! - [`plan`]: the movement segments of a scenario's best plan, to describe a run;
//! - [`fixture`]: `fixtures/sim/*.json`, a scenario plus unknown obstacles, stale windows, noise;
//! - [`passage`]: a door or a gap between objects of a given width, approached at an angle,
//!   driven without a re-plan hook (`fixtures/scenarios/passage-*.json`, the passage report).

// Each test binary and the example use a different part of the support.
#![allow(dead_code)]

pub mod closed_loop;
pub mod fixture;
pub mod passage;
pub mod plan;
pub mod replan;
pub mod run;
