//! Synthetic 1 081-beam scans (270°, 0.25° apart, as a Hokuyo UTM-30LX) for the benchmark, the
//! latency example and the allocation test: a café seen from inside, and a worst case in which
//! every beam hits something just outside the inflated footprint.

/// Beams per scan.
pub const BEAMS: usize = 1081;
/// First beam angle, radians.
pub const ANGLE_MIN: f64 = -135.0 * std::f64::consts::PI / 180.0;
/// Beam spacing, radians.
pub const ANGLE_INCREMENT: f64 = 0.25 * std::f64::consts::PI / 180.0;

/// Ranges seen from (1.5, 2.0) facing +x in a 6 m × 5 m room with two round tables, a
/// person, a chair and a pillar: most beams hit something within 1–4 m.
pub fn cafe_ranges() -> Vec<f32> {
    let origin = (1.5, 2.0);
    let circles = [
        ((3.0, 2.3), 0.4),
        ((2.2, 3.4), 0.25),
        ((4.5, 1.0), 0.5),
        ((2.0, 1.2), 0.22),
    ];
    let boxes = [((3.6, 3.6), (4.4, 4.2))];
    (0..BEAMS)
        .map(|beam| {
            let angle = ANGLE_MIN + beam as f64 * ANGLE_INCREMENT;
            let (dx, dy) = (angle.cos(), angle.sin());
            let mut range = room_exit(origin, (dx, dy), (0.0, 0.0), (6.0, 5.0));
            for &(centre, radius) in &circles {
                if let Some(hit) = ray_circle(origin, (dx, dy), centre, radius) {
                    range = range.min(hit);
                }
            }
            for &(min, max) in &boxes {
                if let Some(hit) = ray_box(origin, (dx, dy), min, max) {
                    range = range.min(hit);
                }
            }
            range as f32
        })
        .collect()
}

/// Every beam between 0.30 and 0.40 m: each point touches about 70 candidate headings.
pub fn cluttered_ranges() -> Vec<f32> {
    (0..BEAMS)
        .map(|beam| (0.35 + 0.05 * (beam as f64 * 0.37).sin()) as f32)
        .collect()
}

fn room_exit(origin: (f64, f64), direction: (f64, f64), min: (f64, f64), max: (f64, f64)) -> f64 {
    let tx = if direction.0 > 0.0 {
        (max.0 - origin.0) / direction.0
    } else if direction.0 < 0.0 {
        (min.0 - origin.0) / direction.0
    } else {
        f64::INFINITY
    };
    let ty = if direction.1 > 0.0 {
        (max.1 - origin.1) / direction.1
    } else if direction.1 < 0.0 {
        (min.1 - origin.1) / direction.1
    } else {
        f64::INFINITY
    };
    tx.min(ty)
}

fn ray_circle(origin: (f64, f64), direction: (f64, f64), centre: (f64, f64), radius: f64) -> Option<f64> {
    let (ox, oy) = (origin.0 - centre.0, origin.1 - centre.1);
    let b = ox * direction.0 + oy * direction.1;
    let c = ox * ox + oy * oy - radius * radius;
    let discriminant = b * b - c;
    if discriminant < 0.0 {
        return None;
    }
    let t = -b - discriminant.sqrt();
    (t > 0.0).then_some(t)
}

fn ray_box(origin: (f64, f64), direction: (f64, f64), min: (f64, f64), max: (f64, f64)) -> Option<f64> {
    let mut near = f64::NEG_INFINITY;
    let mut far = f64::INFINITY;
    for (o, d, lo, hi) in [
        (origin.0, direction.0, min.0, max.0),
        (origin.1, direction.1, min.1, max.1),
    ] {
        if d.abs() < 1e-12 {
            if o < lo || o > hi {
                return None;
            }
        } else {
            let (a, b) = ((lo - o) / d, (hi - o) / d);
            near = near.max(a.min(b));
            far = far.min(a.max(b));
        }
    }
    (near <= far && near > 0.0).then_some(near)
}
