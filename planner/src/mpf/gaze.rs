//! The gaze point (eq. 4.13): where the camera looks while the robot approaches several people,
//! the positions weighted by the inverse of their recognition reliability, so the least reliably
//! recognised person draws the camera most.

use crate::geometry::Point;
use crate::mpf::field::PersonEstimate;

/// Reliabilities below this count as this in the weights, so a person just recognised (r = 0)
/// pulls the gaze hard but finitely.
pub const MIN_GAZE_RELIABILITY: f64 = 1e-3;

/// Σ (pᵢ / rᵢ) / Σ (1 / rᵢ) over the people (eq. 4.13); `None` for nobody. Reliabilities are
/// clamped to [[`MIN_GAZE_RELIABILITY`], 1]; people with a non-finite position are skipped.
///
/// ```
/// use planner::geometry::{Point, Pose};
/// use planner::mpf::field::PersonEstimate;
/// use planner::mpf::gaze::gaze_point;
/// let people = [
///     PersonEstimate { pose_map_person: Pose::new(0.0, 0.0, 0.0), reliability: 0.25 },
///     PersonEstimate { pose_map_person: Pose::new(3.0, 0.0, 0.0), reliability: 0.75 },
/// ];
/// let gaze = gaze_point(&people).unwrap();
/// assert!((gaze - Point::new(0.75, 0.0)).norm() < 1e-12);
/// ```
pub fn gaze_point(people: &[PersonEstimate]) -> Option<Point> {
    let mut weighted = (0.0, 0.0);
    let mut total = 0.0;
    for person in people {
        let position = person.pose_map_person.position;
        if !(position.x.is_finite() && position.y.is_finite()) {
            continue;
        }
        let reliability = if person.reliability.is_nan() {
            MIN_GAZE_RELIABILITY
        } else {
            person.reliability.clamp(MIN_GAZE_RELIABILITY, 1.0)
        };
        let weight = 1.0 / reliability;
        weighted.0 += weight * position.x;
        weighted.1 += weight * position.y;
        total += weight;
    }
    (total > 0.0).then(|| Point::new(weighted.0 / total, weighted.1 / total))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;

    fn person(x: f64, reliability: f64) -> PersonEstimate {
        PersonEstimate {
            pose_map_person: Pose::new(x, 1.0, 0.0),
            reliability,
        }
    }

    #[test]
    fn equal_reliabilities_give_the_centroid() {
        let gaze = gaze_point(&[person(0.0, 0.5), person(2.0, 0.5), person(4.0, 0.5)]).unwrap();
        assert!((gaze - Point::new(2.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn unrecognised_person_draws_the_gaze() {
        let gaze = gaze_point(&[person(0.0, 0.0), person(4.0, 1.0)]).unwrap();
        assert!(gaze.x < 0.01);
    }

    #[test]
    fn nobody_gives_no_gaze_point() {
        assert_eq!(gaze_point(&[]), None);
        assert_eq!(gaze_point(&[person(f64::NAN, 0.5)]), None);
    }
}
