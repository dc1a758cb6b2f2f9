//! Time as an argument: monotonic stamps in nanoseconds.

/// A monotonic time stamp, nanoseconds (the stamps every payload carries, DESIGN.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Stamp {
    /// Nanoseconds since an arbitrary, fixed origin.
    pub nanos: u64,
}

impl Stamp {
    /// A stamp from nanoseconds.
    pub const fn from_nanos(nanos: u64) -> Self {
        Self { nanos }
    }

    /// A stamp from seconds; negative and non-finite input saturate to 0 (and to `u64::MAX`
    /// for +∞), so the conversion never panics.
    pub fn from_secs_f64(seconds: f64) -> Self {
        let nanos = seconds * 1e9;
        Self {
            nanos: if nanos.is_nan() { 0 } else { nanos as u64 },
        }
    }

    /// Seconds since the origin.
    pub fn as_secs_f64(self) -> f64 {
        self.nanos as f64 * 1e-9
    }

    /// Seconds from `earlier` to `self`; 0 when `earlier` is later (a stamp from the future
    /// is not older than anything).
    pub fn seconds_since(self, earlier: Stamp) -> f64 {
        self.nanos.saturating_sub(earlier.nanos) as f64 * 1e-9
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_since_saturates_for_future_stamps() {
        let a = Stamp::from_secs_f64(1.5);
        let b = Stamp::from_secs_f64(2.0);
        assert!((b.seconds_since(a) - 0.5).abs() < 1e-9);
        assert_eq!(a.seconds_since(b), 0.0);
        assert_eq!(Stamp::from_secs_f64(f64::NAN), Stamp::default());
        assert_eq!(Stamp::from_secs_f64(-3.0), Stamp::default());
    }
}
