//! Pure control library for astron: the fuzzy-potential path follower, gaze control, velocity
//! limits and the safety stop.
//!
//! Invariants: no threads, no clocks, no files; `step()` functions take slices, return small
//! `Copy` values and do not allocate. This crate depends on no other crate of the workspace.
//!
//! The controllers themselves are built by the controllers issue; this crate holds the room for
//! them in the layout of DESIGN.md §1.
#![forbid(unsafe_code)]
