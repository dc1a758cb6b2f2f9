//! Lost messages, found by their sequence numbers: every publisher numbers its frames 1, 2, 3, …
//! in [`Header::seq`](crate::wire::Header::seq) (DESIGN.md §3), so a receiver that sees n and
//! then n + k + 1 from the same publisher knows k frames never reached it.
//!
//! Pure bookkeeping, no clock and no I/O: the recorder feeds it every frame it receives with the
//! id iceoryx2 gives the frame's publisher (a topic can have several publishers, each with its
//! own numbering, and a restarted process is a new publisher).

use super::topic::Topic;

/// Publishers followed per topic; when more have been seen, the one heard from least recently
/// is forgotten (its next frame then counts as a first one). Each topic allows four at once
/// (`runtime::transport`); the rest is room for publishers that came and went.
pub const MAX_PUBLISHERS_PER_TOPIC: usize = 16;

/// What one frame's sequence number says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceStep {
    /// The first frame from this publisher: nothing to compare with, so nothing counted (what
    /// it sent before the receiver listened was never the receiver's to lose).
    First,
    /// The next number: nothing lost.
    Next,
    /// `lost` numbers were skipped after `after`.
    Gap {
        /// The last number seen before the gap.
        after: u64,
        /// Frames missing.
        lost: u64,
    },
    /// The number did not go up (a publisher replaying a recording from its start, a
    /// duplicate): followed from here, nothing counted as lost.
    WentBack {
        /// The last number seen before.
        after: u64,
    },
}

#[derive(Debug, Clone, Copy)]
struct PublisherSequence {
    publisher: u128,
    last_seq: u64,
    /// [`SequenceGaps::frames`] when last heard from, for forgetting the oldest.
    heard: u64,
}

/// Per topic: what was lost, and each publisher's last number.
#[derive(Debug, Clone, Default)]
struct TopicSequences {
    publishers: Vec<PublisherSequence>,
    lost: u64,
    went_back: u64,
}

/// Messages lost per topic, counted from sequence gaps per publisher.
///
/// ```
/// use perception_bridge::recording::{SequenceGaps, SequenceStep, Topic};
///
/// let mut gaps = SequenceGaps::default();
/// let publisher = 7;
/// assert_eq!(gaps.observe(Topic::Scan, publisher, 1), SequenceStep::First);
/// assert_eq!(gaps.observe(Topic::Scan, publisher, 2), SequenceStep::Next);
/// assert_eq!(gaps.observe(Topic::Scan, publisher, 5), SequenceStep::Gap { after: 2, lost: 2 });
/// assert_eq!(gaps.lost(Topic::Scan), 2);
/// ```
#[derive(Debug, Clone, Default)]
pub struct SequenceGaps {
    topics: [TopicSequences; Topic::COUNT],
    frames: u64,
}

impl SequenceGaps {
    /// Takes one received frame of `topic` from `publisher` numbered `seq`.
    pub fn observe(&mut self, topic: Topic, publisher: u128, seq: u64) -> SequenceStep {
        self.frames += 1;
        let heard = self.frames;
        let sequences = &mut self.topics[topic.index()];
        let Some(known) = sequences
            .publishers
            .iter_mut()
            .find(|known| known.publisher == publisher)
        else {
            let new = PublisherSequence {
                publisher,
                last_seq: seq,
                heard,
            };
            if sequences.publishers.len() < MAX_PUBLISHERS_PER_TOPIC {
                sequences.publishers.push(new);
            } else if let Some(oldest) = sequences.publishers.iter_mut().min_by_key(|known| known.heard) {
                *oldest = new;
            }
            return SequenceStep::First;
        };
        let after = known.last_seq;
        known.last_seq = seq;
        known.heard = heard;
        if seq <= after {
            sequences.went_back += 1;
            SequenceStep::WentBack { after }
        } else if seq == after + 1 {
            SequenceStep::Next
        } else {
            let lost = seq - after - 1;
            sequences.lost += lost;
            SequenceStep::Gap { after, lost }
        }
    }

    /// Frames of `topic` lost so far.
    pub fn lost(&self, topic: Topic) -> u64 {
        self.topics[topic.index()].lost
    }

    /// Frames lost so far, all topics.
    pub fn total_lost(&self) -> u64 {
        self.topics.iter().map(|topic| topic.lost).sum()
    }

    /// Times a publisher's number of `topic` did not go up.
    pub fn went_back(&self, topic: Topic) -> u64 {
        self.topics[topic.index()].went_back
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_two_five_is_two_lost() {
        let mut gaps = SequenceGaps::default();
        for seq in [1, 2, 5] {
            gaps.observe(Topic::Pose, 1, seq);
        }
        assert_eq!(gaps.lost(Topic::Pose), 2);
        assert_eq!(gaps.total_lost(), 2);
        assert_eq!(gaps.lost(Topic::Scan), 0);
    }

    #[test]
    fn publishers_of_one_topic_are_numbered_apart() {
        let mut gaps = SequenceGaps::default();
        // Two publishers interleaved, each complete: nothing lost.
        for seq in 1..=5 {
            gaps.observe(Topic::Pose, 10, seq);
            gaps.observe(Topic::Pose, 20, seq + 100);
        }
        assert_eq!(gaps.lost(Topic::Pose), 0);
        assert_eq!(
            gaps.observe(Topic::Pose, 20, 108),
            SequenceStep::Gap { after: 105, lost: 2 }
        );
        assert_eq!(gaps.lost(Topic::Pose), 2);
    }

    #[test]
    fn a_first_frame_late_in_a_publishers_numbering_is_not_a_loss() {
        let mut gaps = SequenceGaps::default();
        assert_eq!(gaps.observe(Topic::Scan, 3, 400), SequenceStep::First);
        assert_eq!(gaps.observe(Topic::Scan, 3, 401), SequenceStep::Next);
        assert_eq!(gaps.total_lost(), 0);
    }

    #[test]
    fn a_number_going_back_restarts_the_count_without_a_loss() {
        let mut gaps = SequenceGaps::default();
        for seq in [1, 2, 3, 1, 2, 4] {
            gaps.observe(Topic::Odometry, 5, seq);
        }
        assert_eq!(gaps.went_back(Topic::Odometry), 1);
        assert_eq!(gaps.lost(Topic::Odometry), 1);
    }

    #[test]
    fn the_least_recently_heard_publisher_is_forgotten_when_too_many_were_seen() {
        let mut gaps = SequenceGaps::default();
        for publisher in 0..MAX_PUBLISHERS_PER_TOPIC as u128 {
            gaps.observe(Topic::Status, publisher, 1);
        }
        // Publisher 0 is heard again, so publisher 1 is the oldest and makes room.
        gaps.observe(Topic::Status, 0, 2);
        assert_eq!(gaps.observe(Topic::Status, 99, 1), SequenceStep::First);
        assert_eq!(gaps.observe(Topic::Status, 0, 3), SequenceStep::Next);
        assert_eq!(gaps.observe(Topic::Status, 1, 7), SequenceStep::First);
        assert_eq!(gaps.total_lost(), 0);
    }
}
