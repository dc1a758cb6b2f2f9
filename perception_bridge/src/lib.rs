//! Wire types that cross process boundaries (iceoryx2 payloads), person tracking with
//! recognition reliability, and recording / replay files.
//!
//! Every type that crosses a process boundary lives here so every process agrees on its name.
//! The wire types are built by the runtime issue; this crate holds their room in the layout of
//! DESIGN.md §1.
