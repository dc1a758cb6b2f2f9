//! Sensing characteristics: how well the camera (image) and the microphone (voice) recognise a
//! person from a place, as functions of the distance `d` to the person and the angle `φ` from
//! the person's front (eq. 4.3, 4.4, DESIGN.md §6).
//!
//! **The image characteristic is not eq. 4.3 as printed.** The printed formula (and Fig. 4.12)
//! goes negative at ordinary distances, so it cannot be a reliability (DESIGN.md §7). This module
//! implements a form with the properties the dissertation states for it:
//!
//! ```text
//! r^I(d, φ) = sech²(2 ln(d / d₀)) · (1 − 0.0036 |φ|)      d₀ = 1.1 m, φ in degrees
//!           = (2u / (1 + u²))² · (1 − 0.0036 |φ|)          u = (d / d₀)²
//! ```
//!
//! - peak value 1.0 at d = d₀ = 1.1 m straight in front (φ = 0);
//! - angular factor exactly 1 − 0.0036·|φ| (0.352 behind the person, at 180°);
//! - in [0, 1] everywhere; 0 at the person (too close, the body leaves the view) and falling
//!   off far away (too few pixels), symmetric in log-distance: the value at d₀/k equals the value
//!   at k·d₀ (0.22 at 0.55 m and 2.2 m, 0.07 at 3.3 m);
//! - needs only d², so the per-cell field update takes no square root.
//!
//! A knowledge file can replace it by an expression in `d` and `theta`
//! ([`ImageCharacteristic::Expression`]); values are clamped to [0, 1].
//!
//! The voice characteristic is eq. 4.4 as printed, r^S(d) = 1 / (1 + 5.8 d²).

use crate::geometry::{Point, Pose};
use crate::mpf::expression::Expression;

/// Distance of the image characteristic's peak, metres (Fig. 4.3).
pub const IMAGE_PEAK_DISTANCE: f64 = 1.1;
/// Loss of image reliability per degree away from the person's front (Fig. 4.3).
pub const IMAGE_ANGULAR_SLOPE_PER_DEGREE: f64 = 0.0036;
/// Coefficient of d² in the voice characteristic, 1/m² (eq. 4.4).
pub const VOICE_FALLOFF: f64 = 5.8;

/// The distance factor of the image characteristic from the squared distance: sech²(2 ln(d/d₀)).
/// 0 for non-finite input.
#[inline]
pub fn image_distance_factor(distance_squared: f64) -> f64 {
    let u = distance_squared * (1.0 / (IMAGE_PEAK_DISTANCE * IMAGE_PEAK_DISTANCE));
    let bell = 2.0 * u / (1.0 + u * u);
    if bell.is_finite() {
        bell * bell
    } else {
        0.0
    }
}

/// The angular factor of the image characteristic: 1 − 0.0036·|φ| with φ in degrees, for `angle`
/// in radians (any value; it is wrapped to [−π, π]). 0 for non-finite input.
#[inline]
pub fn image_angular_factor(angle: f64) -> f64 {
    if !angle.is_finite() {
        return 0.0;
    }
    let wrapped = if angle.abs() <= std::f64::consts::PI {
        angle.abs()
    } else {
        let turn = std::f64::consts::TAU;
        (angle - turn * (angle / turn).round()).abs()
    };
    1.0 - IMAGE_ANGULAR_SLOPE_PER_DEGREE * wrapped.to_degrees()
}

/// The image characteristic r^I(d, φ): `distance` in metres, `angle` in radians from the
/// person's front.
///
/// ```
/// use planner::mpf::sensing::image_characteristic;
/// assert!((image_characteristic(1.1, 0.0) - 1.0).abs() < 1e-12);
/// assert!(image_characteristic(1.1, 1.0_f64.to_radians()) < 1.0);
/// ```
#[inline]
pub fn image_characteristic(distance: f64, angle: f64) -> f64 {
    image_distance_factor(distance * distance) * image_angular_factor(angle)
}

/// The voice characteristic r^S(d) = 1 / (1 + 5.8 d²) (eq. 4.4); 0 for non-finite input.
#[inline]
pub fn voice_characteristic(distance: f64) -> f64 {
    voice_characteristic_squared(distance * distance)
}

/// [`voice_characteristic`] from the squared distance.
#[inline]
pub fn voice_characteristic_squared(distance_squared: f64) -> f64 {
    let value = 1.0 / (1.0 + VOICE_FALLOFF * distance_squared);
    if value.is_finite() {
        value
    } else {
        0.0
    }
}

/// atan2(y, x) for the field's per-cell loop: Abramowitz & Stegun 4.4.49 on [0, 1] (error
/// ≤ 2·10⁻⁸ rad), folded to the full circle. Pure arithmetic, so the field is the same bit for
/// bit on every platform, unlike the system libm's atan2; about five times faster here.
/// Returns 0 for (0, 0).
#[inline]
pub fn atan2_approx(y: f64, x: f64) -> f64 {
    let (ay, ax) = (y.abs(), x.abs());
    let (small, large) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if large == 0.0 {
        return 0.0;
    }
    let a = small / large;
    let s = a * a;
    // Estrin's scheme: the same polynomial as Horner's, with a dependency chain of depth 4
    // instead of 8, so neighbouring cells' evaluations overlap in the per-cell loop.
    let s2 = s * s;
    let s4 = s2 * s2;
    let low = (-0.333_331_452_8 + 0.199_935_508_5 * s) + s2 * (-0.142_088_994_4 + 0.106_562_639_3 * s);
    let high = (-0.075_289_640_0 + 0.042_909_613_8 * s) + s2 * (-0.016_165_736_7 + 0.002_866_225_7 * s);
    let r = low + s4 * high;
    let mut angle = a + a * s * r;
    if ay > ax {
        angle = std::f64::consts::FRAC_PI_2 - angle;
    }
    if x < 0.0 {
        angle = std::f64::consts::PI - angle;
    }
    if y < 0.0 {
        -angle
    } else {
        angle
    }
}

/// |atan2(y, x)| in f32 with selects instead of branches, for the field's built-in stencil
/// loop (four cells to an SSE register): [`atan2_approx`]'s polynomial, within 1e-6 rad of it;
/// (0, 0) gives 0, as `atan2_approx` returns.
#[inline]
pub fn abs_atan2_approx_f32(y: f32, x: f32) -> f32 {
    let (ay, ax) = (y.abs(), x.abs());
    let (small, large) = (ay.min(ax), ay.max(ax));
    let a = small / large.max(f32::MIN_POSITIVE);
    let s = a * a;
    let s2 = s * s;
    let s4 = s2 * s2;
    let low = (-0.333_331_45 + 0.199_935_51 * s) + s2 * (-0.142_089 + 0.106_562_64 * s);
    let high = (-0.075_289_64 + 0.042_909_614 * s) + s2 * (-0.016_165_737 + 0.002_866_225_7 * s);
    let r = low + s4 * high;
    let angle = a + a * s * r;
    let angle = if ay > ax {
        std::f32::consts::FRAC_PI_2 - angle
    } else {
        angle
    };
    if x < 0.0 {
        std::f32::consts::PI - angle
    } else {
        angle
    }
}

/// The image characteristic the field uses.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum ImageCharacteristic {
    /// The form documented at the top of this module.
    #[default]
    BuiltIn,
    /// An expression in `d` (metres) and `theta` (radians from the person's front, positive to
    /// their left), from a knowledge file; values are clamped to [0, 1], NaN counts as 0.
    Expression(Box<Expression>),
}

impl ImageCharacteristic {
    /// The characteristic at a squared distance and a signed angle from the person's front.
    #[inline]
    pub fn evaluate(&self, distance_squared: f64, angle: f64) -> f64 {
        match self {
            ImageCharacteristic::BuiltIn => {
                image_distance_factor(distance_squared) * image_angular_factor(angle)
            }
            ImageCharacteristic::Expression(expression) => {
                let value = expression.evaluate(distance_squared.sqrt(), angle);
                if value.is_nan() {
                    0.0
                } else {
                    value.clamp(0.0, 1.0)
                }
            }
        }
    }
}

/// The characteristics of the robot's sensors: image (replaceable) and voice (eq. 4.4).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SensingModel {
    /// The image characteristic r^I.
    pub image: ImageCharacteristic,
}

impl SensingModel {
    /// The image characteristic of the person at `pose_map_person` seen from `point_map`.
    pub fn image_at(&self, pose_map_person: &Pose, point_map: &Point) -> f64 {
        let offset = point_map - pose_map_person.position;
        self.image.evaluate(
            offset.norm_squared(),
            angle_from_front(pose_map_person.yaw, offset.x, offset.y),
        )
    }

    /// The voice characteristic of the person at `pose_map_person` heard from `point_map`.
    pub fn voice_at(&self, pose_map_person: &Pose, point_map: &Point) -> f64 {
        voice_characteristic_squared((point_map - pose_map_person.position).norm_squared())
    }

    /// The reliability the robot can expect for the person when it stands at `point_map`: the
    /// sensing characteristics mixed as the task weighs the modalities,
    /// `(1 − w_S)·r^I + w_S·r^S` (w_S = voice importance, Table 4.2). This is the figure
    /// `astron approach` reports per person.
    pub fn expected_reliability(
        &self,
        pose_map_person: &Pose,
        point_map: &Point,
        voice_importance: f64,
    ) -> f64 {
        (1.0 - voice_importance) * self.image_at(pose_map_person, point_map)
            + voice_importance * self.voice_at(pose_map_person, point_map)
    }
}

/// The signed angle (radians, positive to the person's left) of the offset (`dx`, `dy`) from a
/// person facing `yaw`.
#[inline]
pub fn angle_from_front(yaw: f64, dx: f64, dy: f64) -> f64 {
    let (sin, cos) = yaw.sin_cos();
    atan2_approx(cos * dy - sin * dx, cos * dx + sin * dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_peaks_at_one_point_one_metres_in_front() {
        assert!((image_characteristic(IMAGE_PEAK_DISTANCE, 0.0) - 1.0).abs() < 1e-15);
        let mut best = (0.0, 0.0);
        for step in 1..=600 {
            let distance = step as f64 * 0.005;
            let value = image_characteristic(distance, 0.0);
            assert!((0.0..=1.0).contains(&value));
            if value > best.1 {
                best = (distance, value);
            }
        }
        assert!((best.0 - 1.1).abs() < 0.0051, "peak at {}", best.0);
        assert!(image_characteristic(1.1, 0.3) < 1.0);
    }

    #[test]
    fn image_angular_factor_falls_by_0_0036_per_degree() {
        for degrees in [0.0, 1.0, 10.0, 45.0, 90.0, 135.0, 180.0] {
            let expected = 1.0 - 0.0036 * degrees;
            for sign in [1.0, -1.0] {
                let angle = sign * f64::to_radians(degrees);
                assert!((image_angular_factor(angle) - expected).abs() < 1e-12);
                assert!((image_characteristic(1.1, angle) - expected).abs() < 1e-12);
            }
        }
        // Angles beyond a half turn wrap.
        assert!((image_angular_factor(f64::to_radians(350.0)) - (1.0 - 0.036)).abs() < 1e-12);
    }

    #[test]
    fn image_is_zero_at_the_person_and_symmetric_in_log_distance() {
        assert_eq!(image_characteristic(0.0, 0.0), 0.0);
        for k in [1.5, 2.0, 3.0] {
            let near = image_characteristic(1.1 / k, 0.0);
            let far = image_characteristic(1.1 * k, 0.0);
            assert!((near - far).abs() < 1e-12);
        }
        assert!(image_characteristic(1e200, 0.0) == 0.0);
        assert_eq!(image_characteristic(f64::NAN, 0.0), 0.0);
        assert_eq!(image_characteristic(1.0, f64::INFINITY), 0.0);
    }

    #[test]
    fn voice_decreases_monotonically_from_one() {
        assert_eq!(voice_characteristic(0.0), 1.0);
        let mut previous = 1.0;
        for step in 1..=500 {
            let distance = step as f64 * 0.01;
            let value = voice_characteristic(distance);
            assert!(value < previous);
            assert!((value - 1.0 / (1.0 + 5.8 * distance * distance)).abs() < 1e-15);
            previous = value;
        }
        assert_eq!(voice_characteristic(f64::INFINITY), 0.0);
        assert_eq!(voice_characteristic(f64::NAN), 0.0);
    }

    #[test]
    fn fast_atan2_matches_libm_within_2e_8() {
        let mut worst: f64 = 0.0;
        for i in 0..720 {
            let angle = f64::to_radians(i as f64 * 0.5 - 180.0 + 0.123);
            for radius in [1e-6, 0.3, 7.0] {
                let (y, x) = (radius * angle.sin(), radius * angle.cos());
                worst = worst.max((atan2_approx(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2e-8, "worst {worst}");
        assert_eq!(atan2_approx(0.0, 0.0), 0.0);
        assert_eq!(abs_atan2_approx_f32(0.0, 0.0), 0.0);
        let mut worst_f32: f64 = 0.0;
        for k in 0..10_000 {
            let angle = k as f64 * 0.000_7 - 3.5;
            for scale in [1e-3, 0.7, 3.0] {
                let (y, x) = (scale * angle.sin(), scale * angle.cos());
                let f32_angle = f64::from(abs_atan2_approx_f32(y as f32, x as f32));
                worst_f32 = worst_f32.max((f32_angle - atan2_approx(y, x).abs()).abs());
            }
        }
        assert!(worst_f32 < 1e-6, "f32 worst {worst_f32}");
        assert!((atan2_approx(0.0, -1.0) - std::f64::consts::PI).abs() < 1e-15);
    }

    #[test]
    fn angle_from_front_is_positive_to_the_persons_left() {
        // A person at the origin facing +y: +x is their right, −x their left.
        let yaw = std::f64::consts::FRAC_PI_2;
        assert!((angle_from_front(yaw, 0.0, 1.0)).abs() < 1e-12);
        assert!((angle_from_front(yaw, -1.0, 0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-8);
        assert!((angle_from_front(yaw, 1.0, 0.0) + std::f64::consts::FRAC_PI_2).abs() < 1e-8);
    }

    #[test]
    fn expression_replaces_the_image_characteristic_clamped() {
        let model = SensingModel {
            image: ImageCharacteristic::Expression(Box::new(
                Expression::parse("2 - d - abs(theta)").unwrap(),
            )),
        };
        let person = Pose::new(0.0, 0.0, 0.0);
        assert!((model.image_at(&person, &Point::new(1.5, 0.0)) - 0.5).abs() < 1e-12);
        assert_eq!(model.image_at(&person, &Point::new(0.1, 0.0)), 1.0);
        assert_eq!(model.image_at(&person, &Point::new(-3.0, 0.0)), 0.0);
    }

    #[test]
    fn expected_reliability_mixes_modalities_by_voice_importance() {
        let model = SensingModel::default();
        let person = Pose::new(1.0, 2.0, 0.0);
        let point = Point::new(2.1, 2.0);
        let expected = 0.1 * 1.0 + 0.9 * voice_characteristic(1.1);
        assert!((model.expected_reliability(&person, &point, 0.9) - expected).abs() < 1e-12);
    }
}
