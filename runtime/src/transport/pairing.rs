//! A subscriber that obeys one publisher: the base driver takes `base/cmd_vel` only from the
//! runtime of its robot, not from a replay, a test tool or a second stack's runtime.
//!
//! [`PairedPublisher`] pairs with the first publisher whose live node is named the runtime's
//! ([`super::Role::node_name`]; the role lock makes that node unique per robot and root) and
//! refuses and counts every other sample. When the paired publisher is gone (its runtime
//! stopped, or died and was cleaned up by the next node's start), the next runtime publisher
//! is paired: a restarted runtime drives again without restarting the driver.
//!
//! Node names are not credentials: a process of the same user could name its node like the
//! runtime (it can also write the shared memory directly). The point is that no astron tool
//! and no second stack drives a base by accident.

use core::fmt;

use super::{PortOwner, PublisherId};

/// Publishers not paired, remembered so their node is not looked up again for each sample.
const REMEMBERED: usize = 8;

/// What happened to the pairing since last asked ([`PairedPublisher::take_news`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PairingNews {
    /// Paired with the publisher of this node.
    Paired(PortOwner),
    /// The first sample of a publisher that is refused: its node (`None`: no longer connected
    /// or not identifiable), and whether it is a second runtime while the first is connected.
    Refused {
        /// The publisher's node.
        owner: Option<PortOwner>,
        /// It is named like the runtime, but the paired runtime is still connected.
        second_runtime: bool,
    },
}

impl fmt::Display for PairingNews {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PairingNews::Paired(owner) => write!(f, "taking commands from {owner}"),
            PairingNews::Refused {
                owner,
                second_runtime,
            } => {
                f.write_str("ignoring commands from ")?;
                match owner {
                    Some(owner) => write!(f, "{owner}")?,
                    None => f.write_str("a publisher that is gone")?,
                }
                if *second_runtime {
                    f.write_str(": a second runtime while the paired one is connected")
                } else {
                    f.write_str(": only the robot's runtime commands the base")
                }
            }
        }
    }
}

/// The pairing: which publisher is obeyed, which were refused, how many samples were refused.
#[derive(Debug, Clone)]
pub struct PairedPublisher<Id = PublisherId> {
    node_name: String,
    paired: Option<Id>,
    refused_publishers: [Option<Id>; REMEMBERED],
    next_slot: usize,
    second_runtime: Option<Id>,
    refused: u64,
    news: Vec<PairingNews>,
}

impl<Id: Copy + PartialEq> PairedPublisher<Id> {
    /// Obeys the publisher of the live node named `node_name`.
    pub fn new(node_name: String) -> Self {
        Self {
            node_name,
            paired: None,
            refused_publishers: [None; REMEMBERED],
            next_slot: 0,
            second_runtime: None,
            refused: 0,
            news: Vec::new(),
        }
    }

    /// Whether a sample of `origin` is obeyed. `owner_of` finds a publisher's live node,
    /// `connected` tells whether a publisher is still on the topic; both are asked only about
    /// publishers not judged before.
    pub fn judge(
        &mut self,
        origin: Id,
        owner_of: impl FnOnce(Id) -> Option<PortOwner>,
        connected: impl FnOnce(Id) -> bool,
    ) -> bool {
        if self.paired == Some(origin) {
            return true;
        }
        if self.refused_publishers.contains(&Some(origin)) {
            self.refused += 1;
            return false;
        }
        let owner = owner_of(origin);
        let is_runtime = owner.as_ref().is_some_and(|owner| owner.node == self.node_name);
        if is_runtime && self.paired.is_none_or(|paired| !connected(paired)) {
            self.paired = Some(origin);
            self.news.extend(owner.map(PairingNews::Paired));
            return true;
        }
        self.refused += 1;
        // A second runtime is asked again next time (the first may be gone by then); anything
        // else never becomes the runtime, as node names do not change.
        if !is_runtime {
            self.refused_publishers[self.next_slot] = Some(origin);
            self.next_slot = (self.next_slot + 1) % REMEMBERED;
        }
        if !is_runtime || self.second_runtime != Some(origin) {
            self.news.push(PairingNews::Refused {
                owner,
                second_runtime: is_runtime,
            });
        }
        if is_runtime {
            self.second_runtime = Some(origin);
        }
        false
    }

    /// Samples refused so far.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// Whether a publisher is paired.
    pub fn is_paired(&self) -> bool {
        self.paired.is_some()
    }

    /// What happened since the last call, oldest first.
    pub fn take_news(&mut self) -> std::vec::Drain<'_, PairingNews> {
        self.news.drain(..)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn owner(node: &str, pid: u32) -> Option<PortOwner> {
        Some(PortOwner {
            node: node.to_string(),
            pid,
            executable: "astron".to_string(),
        })
    }

    const RUNTIME: &str = "astron/r/runtime";

    #[test]
    fn only_the_runtime_is_obeyed_and_others_are_counted() {
        let mut gate = PairedPublisher::<u32>::new(RUNTIME.to_string());
        // A replay comes first: refused, its node looked up once.
        assert!(!gate.judge(7, |_| owner("astron/r/replay", 10), |_| true));
        assert!(!gate.judge(7, |_| panic!("looked up again"), |_| true));
        assert!(!gate.is_paired());
        assert!(gate.judge(1, |_| owner(RUNTIME, 11), |_| unreachable!()));
        assert!(gate.judge(1, |_| panic!("looked up again"), |_| true));
        assert!(!gate.judge(7, |_| None, |_| true));
        assert_eq!(gate.refused(), 3);
        let news: Vec<_> = gate.take_news().collect();
        assert_eq!(news.len(), 2);
        assert!(news[0]
            .to_string()
            .contains("ignoring commands from node astron/r/replay"));
        assert!(news[1]
            .to_string()
            .contains("taking commands from node astron/r/runtime (pid 11"));
    }

    #[test]
    fn a_second_runtime_is_refused_until_the_first_is_gone() {
        let mut gate = PairedPublisher::<u32>::new(RUNTIME.to_string());
        assert!(gate.judge(1, |_| owner(RUNTIME, 11), |_| true));
        // `connected(1)`: the first runtime's publisher is still on the topic.
        assert!(!gate.judge(2, |_| owner(RUNTIME, 12), |paired| paired == 1));
        assert!(!gate.judge(2, |_| owner(RUNTIME, 12), |paired| paired == 1));
        // Publisher 1 disconnects (its runtime stopped or was cleaned up after a crash).
        assert!(gate.judge(2, |_| owner(RUNTIME, 12), |_| false));
        assert!(
            !gate.judge(1, |_| None, |_| true),
            "the old runtime's last samples"
        );
        let news: Vec<_> = gate.take_news().collect();
        // One refusal message for the second runtime, not one per sample.
        assert_eq!(
            news.iter()
                .filter(|n| matches!(
                    n,
                    PairingNews::Refused {
                        second_runtime: true,
                        ..
                    }
                ))
                .count(),
            1
        );
        assert!(matches!(&news[2], PairingNews::Paired(o) if o.pid == 12));
    }

    #[test]
    fn many_foreign_publishers_do_not_overflow_the_memory() {
        let mut gate = PairedPublisher::<u32>::new(RUNTIME.to_string());
        for id in 100..100 + 3 * REMEMBERED as u32 {
            assert!(!gate.judge(id, |_| owner("tool", id), |_| true));
        }
        assert_eq!(gate.refused(), 3 * REMEMBERED as u64);
    }
}
