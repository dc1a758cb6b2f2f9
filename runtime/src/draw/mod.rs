//! SVG drawings, all on one [`Canvas`] (map metres to pixels, y up) with one way of drawing a
//! shape, an object's colour and escaped text:
//!
//! - [`plan`]: a scenario with its action graph, every strategy and the chosen plan
//!   (`astron plan --svg`);
//! - [`field`]: the multimodal potential field as a heat map with the people, the destination
//!   and the path (`astron approach --svg`);
//! - [`run`]: an executed run over the map (`astron demo`'s `run.svg`).

use std::fmt::Write as _;

use planner::geometry::{Point, Shape};
use planner::world::World;

/// Field heat map drawings.
pub mod field;
/// Plan drawings.
pub mod plan;
/// Run drawings.
pub mod run;

/// Pixels per metre of plan and run drawings.
pub const SCALE: f64 = 90.0;
/// Margin around the map, pixels.
pub const MARGIN: f64 = 20.0;

/// Map coordinates to pixels: `scale` pixels per metre, y up, [`MARGIN`] round the map.
#[derive(Debug, Clone, Copy)]
pub struct Canvas {
    min: Point,
    max: Point,
    scale: f64,
}

impl Canvas {
    /// The canvas of `world`'s map at [`SCALE`].
    pub fn of(world: &World) -> Self {
        Self::with_scale(world, SCALE)
    }
    /// The canvas of `world`'s map at `scale` pixels per metre.
    pub fn with_scale(world: &World, scale: f64) -> Self {
        Self {
            min: world.map.min,
            max: world.map.max,
            scale,
        }
    }
    /// Pixels per metre.
    pub fn scale(&self) -> f64 {
        self.scale
    }
    /// Pixel column of map `x`.
    pub fn x(&self, x: f64) -> f64 {
        MARGIN + (x - self.min.x) * self.scale
    }
    /// Pixel row of map `y`.
    pub fn y(&self, y: f64) -> f64 {
        MARGIN + (self.max.y - y) * self.scale
    }
    /// Width with the margins, pixels.
    pub fn width(&self) -> f64 {
        2.0 * MARGIN + (self.max.x - self.min.x) * self.scale
    }
    /// Height with the margins, pixels.
    pub fn height(&self) -> f64 {
        2.0 * MARGIN + (self.max.y - self.min.y) * self.scale
    }
    /// SVG `points` of a polyline.
    pub fn polyline(&self, points: &[Point]) -> String {
        points
            .iter()
            .map(|p| format!("{:.1},{:.1}", self.x(p.x), self.y(p.y)))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// Text labels on a drawing, each placed beside its point where it overlaps no label placed
/// before (the first of eight places round the point that is free; the first place when none
/// is), as boxes estimated from the text (a character at most 0.6 of the font size wide).
#[derive(Debug, Default)]
pub struct Labels {
    /// The boxes taken: left, top, right, bottom, pixels.
    taken: Vec<[f64; 4]>,
}

impl Labels {
    /// Font size of the labels, pixels.
    pub const FONT: f64 = 12.0;

    /// Places `text` in `colour` beside map point `at` and appends its element to `svg`.
    pub fn place(&mut self, canvas: &Canvas, at: Point, text: &str, colour: &str, svg: &mut String) {
        let (x, y) = (canvas.x(at.x), canvas.y(at.y));
        let width = 0.6 * Self::FONT * text.chars().count() as f64;
        let height = Self::FONT;
        // Left and baseline of each place: right, left, above, below, then the diagonals.
        let places = [
            (x + 10.0, y + 4.0),
            (x - 10.0 - width, y + 4.0),
            (x - 0.5 * width, y - 12.0),
            (x - 0.5 * width, y + 20.0),
            (x + 10.0, y - 10.0),
            (x - 10.0 - width, y - 10.0),
            (x + 10.0, y + 18.0),
            (x - 10.0 - width, y + 18.0),
        ];
        let boxed = |(left, baseline): (f64, f64)| [left, baseline - height, left + width, baseline + 2.0];
        let overlaps = |a: &[f64; 4], b: &[f64; 4]| a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3];
        let inside =
            |b: &[f64; 4]| b[0] >= 0.0 && b[1] >= 0.0 && b[2] <= canvas.width() && b[3] <= canvas.height();
        let chosen = places
            .iter()
            .copied()
            .find(|&place| {
                let candidate = boxed(place);
                inside(&candidate) && !self.taken.iter().any(|taken| overlaps(taken, &candidate))
            })
            .unwrap_or(places[0]);
        self.taken.push(boxed(chosen));
        let _ = writeln!(
            svg,
            r#"<text class="label" x="{:.1}" y="{:.1}" font-size="{}" fill="{colour}">{}</text>"#,
            chosen.0,
            chosen.1,
            Self::FONT,
            escape(text)
        );
    }
}

/// A scale bar in the bottom margin of a drawing of height `height` (pixels): the longest of
/// 0.1, 0.2, 0.5, 1, 2, 5, 10, 20 and 50 m that spans at most a quarter of the width.
pub fn scale_bar(canvas: &Canvas, height: f64) -> String {
    let most = 0.25 * (canvas.width() - 2.0 * MARGIN);
    let metres = [0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0]
        .into_iter()
        .rev()
        .find(|&m| m * canvas.scale() <= most)
        .unwrap_or(0.1);
    let (x, y) = (MARGIN, height - 0.35 * MARGIN);
    let length = metres * canvas.scale();
    format!(
        concat!(
            r##"<g class="scale-bar"><line x1="{x:.1}" y1="{y:.1}" x2="{end:.1}" y2="{y:.1}" stroke="#000" stroke-width="3"/>"##,
            r##"<text x="{text:.1}" y="{base:.1}" font-size="11">{metres} m</text></g>"##,
            "
"
        ),
        x = x,
        y = y,
        end = x + length,
        text = x + length + 6.0,
        base = y + 4.0,
        metres = metres
    )
}

/// Legend labels longer than the legend column end in an ellipsis.
pub(crate) fn shorten_label(text: &str) -> String {
    const MOST: usize = 44;
    if text.chars().count() <= MOST {
        text.to_owned()
    } else {
        text.chars().take(MOST - 1).chain(std::iter::once('…')).collect()
    }
}

/// `text` escaped for SVG text content.
pub fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// One shape as an SVG element with the attributes `style`.
pub fn shape_element(canvas: &Canvas, shape: &Shape, position: Point, yaw: f64, style: &str) -> String {
    match *shape {
        Shape::Circle { radius } => format!(
            r#"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" {style}/>"#,
            canvas.x(position.x),
            canvas.y(position.y),
            radius * canvas.scale
        ),
        Shape::Rect { length, width } => format!(
            r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" transform="rotate({:.2} {:.1} {:.1})" {style}/>"#,
            canvas.x(position.x) - 0.5 * length * canvas.scale,
            canvas.y(position.y) - 0.5 * width * canvas.scale,
            length * canvas.scale,
            width * canvas.scale,
            -yaw.to_degrees(),
            canvas.x(position.x),
            canvas.y(position.y)
        ),
    }
}

/// A line from `a` to `b` (map frame), styled by the group it is in.
pub fn line_element(canvas: &Canvas, a: Point, b: Point) -> String {
    format!(
        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}"/>"#,
        canvas.x(a.x),
        canvas.y(a.y),
        canvas.x(b.x),
        canvas.y(b.y)
    )
}

/// Every wall of `world` as a rectangle with the attributes `style`, one element a line.
pub fn walls(canvas: &Canvas, world: &World, style: &str) -> String {
    world
        .walls
        .iter()
        .map(|wall| {
            let (shape, pose) = wall.as_rect();
            shape_element(canvas, &shape, pose.position, pose.yaw, style) + "\n"
        })
        .collect()
}

/// The occupancy grid of `world`'s map, if it has one: blocked cells as runs of rectangles per
/// row, occupied ones dark and unknown ones grey, in one group placed and turned by the grid's
/// origin; empty for a rectangle map.
pub fn occupancy(canvas: &Canvas, world: &World) -> String {
    let Some(grid) = &world.grid else {
        return String::new();
    };
    let [x, y, yaw] = grid.origin();
    let resolution = grid.resolution();
    let mut svg = String::new();
    for (class, fill, wanted) in [("occupied", "#333", true), ("unknown", "#c4c4c4", false)] {
        let _ = writeln!(
            svg,
            r#"<g class="map-{class}" fill="{fill}" shape-rendering="crispEdges" transform="translate({:.2} {:.2}) rotate({:.3}) scale({:.3} {:.3})">"#,
            canvas.x(x),
            canvas.y(y),
            -yaw.to_degrees(),
            canvas.scale(),
            -canvas.scale()
        );
        for row in 0..grid.height() {
            let mut column = 0;
            while column < grid.width() {
                let kind = |c: usize| {
                    let value = grid.value(c, row);
                    let blocked =
                        value == planner::occupancy::UNKNOWN || value >= planner::occupancy::BLOCKED_FROM;
                    blocked.then_some(value != planner::occupancy::UNKNOWN)
                };
                if kind(column) != Some(wanted) {
                    column += 1;
                    continue;
                }
                let start = column;
                while column < grid.width() && kind(column) == Some(wanted) {
                    column += 1;
                }
                let _ = writeln!(
                    svg,
                    r#"<rect x="{}" y="{}" width="{}" height="{resolution}"/>"#,
                    start as f64 * resolution,
                    row as f64 * resolution,
                    (column - start) as f64 * resolution
                );
            }
        }
        svg.push_str("</g>\n");
    }
    svg
}

/// The fill colour of object `index` by its label.
pub fn object_fill(world: &World, index: usize) -> &'static str {
    let object = &world.objects[index];
    match object.label.as_str() {
        "table" => "#c8a27a",
        "chair" => "#e9c46a",
        "person" if object.seated_on.is_some() => "#457b9d",
        "person" => "#e63946",
        "bottle" => "#2a9d8f",
        _ => "#999999",
    }
}
