//! A copy of the approach task's potential field for a viewer (the Foxglove live view's
//! `/field`), taken in the loop thread without allocating and without ever waiting.
//!
//! [`field_tap`] makes two snapshot buffers up front and a pair of channels of one: the loop's
//! [`FieldTap`] fills a spare buffer at most `rate_hz` times a second and hands it over if the
//! viewer has taken the previous one; the viewer's [`FieldFeed`] takes it and gives the buffer
//! back. A field larger than the buffers, no spare buffer or a full channel all skip that
//! copy (counted in [`FieldTap::skipped`]).

use crossbeam_channel::{Receiver, Sender, TrySendError};
use planner::mpf::field::MultimodalField;

/// One copy of the field: its grid and each cell's potential (blocked cells `NaN`).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSnapshot {
    /// When it was taken, monotonic ns.
    pub stamp_ns: u64,
    /// Lower-left corner of cell 0, map frame, metres.
    pub origin: [f64; 2],
    /// Cell size, metres.
    pub resolution: f64,
    /// Cells per row.
    pub columns: usize,
    /// Rows.
    pub rows: usize,
    /// Potential per cell, row by row; `NaN` where the field is blocked.
    pub potential: Vec<f32>,
}

/// The loop's end.
#[derive(Debug)]
pub struct FieldTap {
    full: Sender<Box<FieldSnapshot>>,
    spare: Receiver<Box<FieldSnapshot>>,
    /// To put back a buffer it took and could not use.
    put_back: Sender<Box<FieldSnapshot>>,
    gap_ns: u64,
    last_ns: Option<u64>,
    skipped: u64,
}

/// The viewer's end.
#[derive(Debug)]
pub struct FieldFeed {
    full: Receiver<Box<FieldSnapshot>>,
    spare: Sender<Box<FieldSnapshot>>,
}

/// A tap for fields of up to `max_cells` cells, copied at most `rate_hz` times a second.
pub fn field_tap(max_cells: usize, rate_hz: f64) -> (FieldTap, FieldFeed) {
    let (full_tx, full_rx) = crossbeam_channel::bounded(1);
    let (spare_tx, spare_rx) = crossbeam_channel::bounded(2);
    for _ in 0..2 {
        let buffer = Box::new(FieldSnapshot {
            stamp_ns: 0,
            origin: [0.0; 2],
            resolution: 0.0,
            columns: 0,
            rows: 0,
            potential: Vec::with_capacity(max_cells),
        });
        // Capacity 2, two buffers: always room.
        let _ = spare_tx.try_send(buffer);
    }
    let tap = FieldTap {
        full: full_tx,
        spare: spare_rx,
        put_back: spare_tx.clone(),
        gap_ns: if rate_hz > 0.0 {
            (1e9 / rate_hz) as u64
        } else {
            u64::MAX
        },
        last_ns: None,
        skipped: 0,
    };
    (
        tap,
        FieldFeed {
            full: full_rx,
            spare: spare_tx,
        },
    )
}

impl FieldTap {
    /// Offers `field` as it is at `now_ns`; copies it if a copy is due and a buffer is free.
    /// Never allocates, never blocks.
    pub fn offer(&mut self, now_ns: u64, field: &MultimodalField) {
        if self
            .last_ns
            .is_some_and(|last| now_ns.saturating_sub(last) < self.gap_ns)
        {
            return;
        }
        self.last_ns = Some(now_ns);
        let Ok(mut buffer) = self.spare.try_recv() else {
            self.skipped += 1;
            return;
        };
        let grid = field.grid();
        let potential = field.potential();
        if potential.len() > buffer.potential.capacity() {
            self.skipped += 1;
            // Back where it came from: there is room for it (it was just taken out).
            let _ = self.put_back.try_send(buffer);
            return;
        }
        buffer.stamp_ns = now_ns;
        buffer.origin = [grid.origin.x, grid.origin.y];
        buffer.resolution = grid.resolution;
        buffer.columns = grid.columns;
        buffer.rows = grid.rows;
        buffer.potential.clear();
        let blocked = field.blocked();
        buffer
            .potential
            .extend(
                potential
                    .iter()
                    .zip(blocked)
                    .map(|(&value, &blocked)| if blocked { f32::NAN } else { value as f32 }),
            );
        match self.full.try_send(buffer) {
            Ok(()) => {}
            Err(TrySendError::Full(buffer) | TrySendError::Disconnected(buffer)) => {
                self.skipped += 1;
                let _ = self.put_back.try_send(buffer);
            }
        }
    }

    /// Copies skipped: no free buffer, a full channel, or a field too large.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

impl FieldFeed {
    /// The newest field copy, if one came; hand it back with [`FieldFeed::give_back`].
    pub fn take(&self) -> Option<Box<FieldSnapshot>> {
        self.full.try_recv().ok()
    }

    /// Returns a buffer to the loop.
    pub fn give_back(&self, snapshot: Box<FieldSnapshot>) {
        let _ = self.spare.try_send(snapshot);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::mpf::approach::{ApproachParams, ApproachPlanner};
    use planner::mpf::sensing::SensingModel;

    fn planner() -> ApproachPlanner {
        let world = crate::test_support::exp2();
        ApproachPlanner::for_world(
            &world,
            &world.initial_state(),
            ApproachParams::default(),
            SensingModel::default(),
        )
        .unwrap()
    }

    #[test]
    fn the_tap_copies_at_its_rate_and_never_holds_the_loop() {
        let planner = planner();
        let field = planner.field();
        let (mut tap, feed) = field_tap(field.potential().len(), 2.0);
        tap.offer(0, field);
        let first = feed.take().expect("the first offer is copied");
        assert_eq!(first.potential.len(), field.potential().len());
        assert_eq!(first.columns * first.rows, first.potential.len());
        let blocked = field.blocked().iter().filter(|&&b| b).count();
        assert_eq!(first.potential.iter().filter(|v| v.is_nan()).count(), blocked);
        // 100 ms later: not due at 2 Hz.
        tap.offer(100_000_000, field);
        assert!(feed.take().is_none());
        // Due, but the viewer has not taken the last copy: one buffer is out, one is free.
        tap.offer(600_000_000, field);
        tap.offer(1_200_000_000, field);
        assert!(feed.take().is_some());
        assert_eq!(
            tap.skipped(),
            1,
            "no spare buffer: one with the viewer, one in the channel"
        );
        // With both buffers out, the loop skips instead of waiting or allocating.
        tap.offer(1_800_000_000, field);
        assert_eq!(tap.skipped(), 2);
        feed.give_back(first);
        tap.offer(2_400_000_000, field);
        assert!(feed.take().is_some());
    }

    #[test]
    fn a_field_larger_than_the_buffers_is_skipped_and_the_buffer_kept() {
        let planner = planner();
        let field = planner.field();
        let (mut tap, feed) = field_tap(field.potential().len() - 1, 10.0);
        tap.offer(0, field);
        tap.offer(1_000_000_000, field);
        tap.offer(2_000_000_000, field);
        assert!(feed.take().is_none());
        assert_eq!(
            tap.skipped(),
            3,
            "each offer found a buffer, too small, and put it back"
        );
    }
}
