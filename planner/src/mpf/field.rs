//! Potentials (eq. 4.5–4.11): the obstacle potential P^O, the image and voice potentials P^I and
//! P^S of each person, and the multi-person field
//!
//! ```text
//! P = Σᵢ [ (1 − r̄·w_S)·P^I_i + r̄·w_S·P^S_i ] + Σⱼ P^O_j,   P^I_i = −(1 − rᵢ)·r^I_i,   P^S_i = −r^S_i
//! ```
//!
//! with rᵢ the current recognition reliability of person i, r̄ their mean and w_S the task's
//! voice importance: the less reliably a person is recognised, the more the robot wants to see
//! them; the more the task needs speech, the more it wants to be heard.
//!
//! The obstacle potential of one obstacle is a sigmoid of the signed distance s from the robot's
//! centre to the obstacle's footprint inflated by the robot radius (s < 0: collision),
//! `A·(L(s) − L(s_c)) / (1 − L(s_c))` with `L(s) = 1 / (1 + exp(s / w))`, and 0 beyond the reach
//! s_c: continuous everywhere, A deep inside, A/2-ish at contact, 0 from s_c on. Cells with s < 0
//! are also *blocked*: the destination is never there and the path search never enters them.
//!
//! Cost model: the obstacle potential of the map is computed once per map ([`ObstacleMap`]);
//! each person's image, voice and body terms are computed once per pose into a window around
//! them (a *stencil*, the characteristics tapered to 0 between `person_cutoff − person_taper` and
//! `person_cutoff`), so a tick whose people did not move only re-weights the stencils by the new
//! reliabilities. A stencil holds its image and voice terms in f32, within 1e-6 of the f64
//! formula (tested), so the built-in characteristics are computed four cells at a time; the
//! field itself sums them in f64. Every buffer is allocated when the field is made;
//! [`MultimodalField::update`] does not allocate.

use crate::geometry::{Aabb, Obstacle, Point, Pose, Shape};
use crate::mpf::grid::Grid;
use crate::mpf::sensing::{
    abs_atan2_approx_f32, atan2_approx, ImageCharacteristic, SensingModel, IMAGE_ANGULAR_SLOPE_PER_DEGREE,
    IMAGE_PEAK_DISTANCE, VOICE_FALLOFF,
};
use crate::occupancy::OccupancyGrid;

/// Most people one field holds (the issue's measurements use up to 8).
pub const MAX_PEOPLE: usize = 16;
/// Most escape potentials (§4.6.4) one field holds at once.
pub const MAX_ESCAPE_POTENTIALS: usize = 8;

/// Shape of the obstacle potential.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleParams {
    /// Value deep inside an obstacle, A.
    pub amplitude: f64,
    /// Sigmoid width w, metres.
    pub width: f64,
    /// Clearance s_c from which the potential is 0, metres.
    pub reach: f64,
}

impl Default for ObstacleParams {
    fn default() -> Self {
        Self {
            amplitude: 1.0,
            width: 0.025,
            reach: 0.25,
        }
    }
}

impl ObstacleParams {
    /// The potential at signed clearance `clearance` (metres from the inflated footprint,
    /// negative inside it).
    #[inline]
    pub fn potential(&self, clearance: f64) -> f64 {
        if clearance >= self.reach {
            return 0.0;
        }
        let logistic = |s: f64| 1.0 / (1.0 + (s / self.width).exp());
        let floor = logistic(self.reach);
        self.amplitude * (logistic(clearance) - floor) / (1.0 - floor)
    }

    /// How far from an obstacle's footprint the potential reaches, robot radius included.
    pub fn extent(&self, robot_radius: f64) -> f64 {
        robot_radius + self.reach
    }
}

/// Signed distance from `point` to the outline of `shape` placed at `pose`: positive outside,
/// negative inside.
pub fn signed_distance(shape: &Shape, pose: &Pose, point: &Point) -> f64 {
    let offset = point - pose.position;
    match *shape {
        Shape::Circle { radius } => offset.norm() - radius,
        Shape::Rect { length, width } => {
            let (sin, cos) = pose.yaw.sin_cos();
            let local_x = (cos * offset.x + sin * offset.y).abs() - 0.5 * length;
            let local_y = (-sin * offset.x + cos * offset.y).abs() - 0.5 * width;
            let outside = local_x.max(0.0).hypot(local_y.max(0.0));
            let inside = local_x.max(local_y).min(0.0);
            outside + inside
        }
    }
}

/// Signed distance from `point` to the map border as a wall: positive inside the map.
pub fn border_distance(map: &Aabb, point: &Point) -> f64 {
    (point.x - map.min.x)
        .min(map.max.x - point.x)
        .min(point.y - map.min.y)
        .min(map.max.y - point.y)
}

/// The obstacle potential and the blocked cells of one map (one world state's obstacles and the
/// border), per cell of a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleMap {
    /// Σⱼ P^O_j per cell.
    pub potential: Vec<f64>,
    /// True where the robot disc would touch an obstacle or leave the map.
    pub blocked: Vec<bool>,
}

impl ObstacleMap {
    /// The obstacle potential of `obstacles` and the border of `map` on `grid`, for a robot
    /// disc of `robot_radius`.
    pub fn build(
        grid: &Grid,
        map: &Aabb,
        obstacles: &[Obstacle],
        robot_radius: f64,
        params: &ObstacleParams,
    ) -> Self {
        let mut result = Self {
            potential: vec![0.0; grid.len()],
            blocked: vec![false; grid.len()],
        };
        for cell in 0..grid.len() {
            let clearance = border_distance(map, &grid.centre(cell)) - robot_radius;
            result.potential[cell] = params.potential(clearance);
            result.blocked[cell] = clearance < 0.0;
        }
        for obstacle in obstacles {
            result.add_shape(grid, &obstacle.shape, &obstacle.pose, robot_radius, params, true);
        }
        result
    }

    /// Adds the potential of an occupancy grid's blocked cells (unknown ones and the space
    /// outside it included, [`OccupancyGrid::clearance`]) and marks the cells they block: the
    /// static map of a grid scenario as one obstacle.
    pub fn add_occupancy(
        &mut self,
        grid: &Grid,
        occupancy: &OccupancyGrid,
        robot_radius: f64,
        params: &ObstacleParams,
    ) {
        for cell in 0..grid.len() {
            let clearance = occupancy.clearance(&grid.centre(cell)) - robot_radius;
            self.potential[cell] += params.potential(clearance);
            if clearance < 0.0 {
                self.blocked[cell] = true;
            }
        }
    }

    /// Adds the potential of `shape` at `pose`; marks the cells it blocks when `blocks`.
    pub fn add_shape(
        &mut self,
        grid: &Grid,
        shape: &Shape,
        pose: &Pose,
        robot_radius: f64,
        params: &ObstacleParams,
        blocks: bool,
    ) {
        let reach = shape.circumradius() + params.extent(robot_radius);
        let Some(((column_low, column_high), (row_low, row_high))) = grid.window(&pose.position, reach)
        else {
            return;
        };
        for row in row_low..=row_high {
            for column in column_low..=column_high {
                let cell = grid.index(column, row);
                let clearance = signed_distance(shape, pose, &grid.centre(cell)) - robot_radius;
                self.potential[cell] += params.potential(clearance);
                if blocks && clearance < 0.0 {
                    self.blocked[cell] = true;
                }
            }
        }
    }
}

/// Parameters of the multimodal field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldParams {
    /// Obstacle potential shape.
    pub obstacle: ObstacleParams,
    /// Distance from a person beyond which their image and voice terms are 0, metres.
    pub person_cutoff: f64,
    /// Width of the smooth taper to 0 just inside the cut-off, metres.
    pub person_taper: f64,
    /// Radius of a person's body as an obstacle, metres (the scenario's person discs are 0.25).
    pub person_radius: f64,
}

impl Default for FieldParams {
    fn default() -> Self {
        Self {
            obstacle: ObstacleParams::default(),
            person_cutoff: 3.0,
            person_taper: 0.5,
            person_radius: 0.25,
        }
    }
}

/// What the field knows of one person: where they are and how reliably they are recognised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PersonEstimate {
    /// Position and facing direction, map frame.
    pub pose_map_person: Pose,
    /// Current recognition reliability rᵢ in [0, 1].
    pub reliability: f64,
}

/// Why a field update was refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FieldUpdateError {
    /// More people than [`MAX_PEOPLE`].
    #[error("{0} people, more than the field's capacity of {MAX_PEOPLE}")]
    TooManyPeople(usize),
    /// A person's pose is not finite.
    #[error("person {0} has a non-finite pose")]
    NonFinitePose(usize),
    /// A person's reliability is outside [0, 1].
    #[error("person {index} has reliability {reliability}, outside [0, 1]")]
    ReliabilityOutOfRange {
        /// Index of the person in the input.
        index: usize,
        /// The value given.
        reliability: f64,
    },
    /// The voice importance is outside [0, 1].
    #[error("voice importance {0} is outside [0, 1]")]
    VoiceImportanceOutOfRange(f64),
}

/// The escape-potential list is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("already {MAX_ESCAPE_POTENTIALS} escape potentials; clear them first")]
pub struct EscapePotentialFullError;

/// One person's terms on a window of the grid, valid for one pose.
#[derive(Debug, Clone)]
struct Stencil {
    pose: Option<Pose>,
    columns: (usize, usize),
    rows: (usize, usize),
    /// Per row of the window, the columns (offsets into the row) whose image or voice term may
    /// be non-zero; the rest of the row is exactly 0 and is skipped when re-weighting.
    spans: Vec<(usize, usize)>,
    image: Vec<f32>,
    voice: Vec<f32>,
    /// The body's own window (within the stencil's) and its potential and blocking there: the
    /// body reaches about half a metre, a small part of the sensing cut-off.
    body_columns: (usize, usize),
    body_rows: (usize, usize),
    body: Vec<f64>,
    body_blocked: Vec<bool>,
}

impl Stencil {
    fn with_capacity(cells: usize, rows: usize, body_cells: usize) -> Self {
        Self {
            pose: None,
            columns: (1, 0),
            rows: (1, 0),
            spans: Vec::with_capacity(rows),
            image: Vec::with_capacity(cells),
            voice: Vec::with_capacity(cells),
            body_columns: (1, 0),
            body_rows: (1, 0),
            body: Vec::with_capacity(body_cells),
            body_blocked: Vec::with_capacity(body_cells),
        }
    }
}

/// The multimodal potential field over a grid: the map's obstacle potential (cached), escape
/// potentials, and the terms of up to [`MAX_PEOPLE`] people.
#[derive(Debug, Clone)]
pub struct MultimodalField {
    grid: Grid,
    robot_radius: f64,
    params: FieldParams,
    sensing: SensingModel,
    map_obstacles: ObstacleMap,
    escapes: Vec<(Point, f64)>,
    base: ObstacleMap,
    potential: Vec<f64>,
    blocked: Vec<bool>,
    stencils: Vec<Stencil>,
    people: usize,
}

impl MultimodalField {
    /// A field on `grid` over the obstacles of one map (its border and `obstacles`, people to be
    /// approached excluded: they come with each update), for a robot disc of `robot_radius`.
    pub fn new(
        grid: Grid,
        map: &Aabb,
        obstacles: &[Obstacle],
        robot_radius: f64,
        params: FieldParams,
        sensing: SensingModel,
    ) -> Self {
        let map_obstacles = ObstacleMap::build(&grid, map, obstacles, robot_radius, &params.obstacle);
        let reach = params
            .person_cutoff
            .max(params.person_radius + params.obstacle.extent(robot_radius));
        let side = 2 * (reach / grid.resolution).ceil() as usize + 2;
        let body_reach = params.person_radius + params.obstacle.extent(robot_radius);
        let body_side = 2 * (body_reach / grid.resolution).ceil() as usize + 2;
        Self {
            grid,
            robot_radius,
            params,
            sensing,
            base: map_obstacles.clone(),
            potential: map_obstacles.potential.clone(),
            blocked: map_obstacles.blocked.clone(),
            map_obstacles,
            escapes: Vec::with_capacity(MAX_ESCAPE_POTENTIALS),
            stencils: (0..MAX_PEOPLE)
                .map(|_| Stencil::with_capacity(side * side, side, body_side * body_side))
                .collect(),
            people: 0,
        }
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The field value per cell after the last update.
    pub fn potential(&self) -> &[f64] {
        &self.potential
    }

    /// The blocked cells after the last update (map obstacles and people's bodies).
    pub fn blocked(&self) -> &[bool] {
        &self.blocked
    }

    /// The obstacle potential of the map plus the escape potentials, without people.
    pub fn obstacle_potential(&self) -> &[f64] {
        &self.base.potential
    }

    /// Adds an occupancy grid's potential to the map's ([`ObstacleMap::add_occupancy`]); for a
    /// field just made, before its first update.
    pub fn add_occupancy(&mut self, occupancy: &OccupancyGrid) {
        self.map_obstacles
            .add_occupancy(&self.grid, occupancy, self.robot_radius, &self.params.obstacle);
        self.base = self.map_obstacles.clone();
        self.potential.clone_from(&self.map_obstacles.potential);
        self.blocked.clone_from(&self.map_obstacles.blocked);
    }

    /// The cells the map's obstacles block, without people.
    pub fn obstacle_blocked(&self) -> &[bool] {
        &self.base.blocked
    }

    /// The robot radius the obstacles are inflated by.
    pub fn robot_radius(&self) -> f64 {
        self.robot_radius
    }

    /// The sensing model.
    pub fn sensing(&self) -> &SensingModel {
        &self.sensing
    }

    /// The parameters.
    pub fn params(&self) -> &FieldParams {
        &self.params
    }

    /// Adds an obstacle-shaped potential (a disc of `radius` at `point`, inflated by the robot
    /// radius like any obstacle, but not blocking) to push the destination out of a local
    /// minimum the robot is stuck in (§4.6.4). Takes effect at the next update.
    pub fn add_escape_potential(
        &mut self,
        point: Point,
        radius: f64,
    ) -> Result<(), EscapePotentialFullError> {
        if self.escapes.len() == MAX_ESCAPE_POTENTIALS {
            return Err(EscapePotentialFullError);
        }
        self.escapes.push((point, radius.max(0.0)));
        self.rebuild_base();
        Ok(())
    }

    /// Removes every escape potential.
    pub fn clear_escape_potentials(&mut self) {
        self.escapes.clear();
        self.rebuild_base();
    }

    fn rebuild_base(&mut self) {
        self.base.potential.copy_from_slice(&self.map_obstacles.potential);
        self.base.blocked.copy_from_slice(&self.map_obstacles.blocked);
        for &(point, radius) in &self.escapes {
            let pose = Pose {
                position: point,
                yaw: 0.0,
            };
            let shape = Shape::Circle { radius };
            self.base.add_shape(
                &self.grid,
                &shape,
                &pose,
                self.robot_radius,
                &self.params.obstacle,
                false,
            );
        }
    }

    /// Recomputes the field for `people` and the task's voice importance w_S. Stencils of people
    /// whose pose is unchanged since the previous update (same input slot) are reused.
    pub fn update(
        &mut self,
        people: &[PersonEstimate],
        voice_importance: f64,
    ) -> Result<(), FieldUpdateError> {
        if people.len() > MAX_PEOPLE {
            return Err(FieldUpdateError::TooManyPeople(people.len()));
        }
        if !(0.0..=1.0).contains(&voice_importance) {
            return Err(FieldUpdateError::VoiceImportanceOutOfRange(voice_importance));
        }
        for (index, person) in people.iter().enumerate() {
            let pose = &person.pose_map_person;
            if !(pose.position.x.is_finite() && pose.position.y.is_finite() && pose.yaw.is_finite()) {
                return Err(FieldUpdateError::NonFinitePose(index));
            }
            if !(0.0..=1.0).contains(&person.reliability) {
                return Err(FieldUpdateError::ReliabilityOutOfRange {
                    index,
                    reliability: person.reliability,
                });
            }
        }
        self.potential.copy_from_slice(&self.base.potential);
        self.blocked.copy_from_slice(&self.base.blocked);
        self.people = people.len();
        if people.is_empty() {
            return Ok(());
        }
        let mean_reliability = people.iter().map(|p| p.reliability).sum::<f64>() / people.len() as f64;
        let voice_weight = mean_reliability * voice_importance;
        for (slot, person) in people.iter().enumerate() {
            if self.stencils[slot].pose != Some(person.pose_map_person) {
                self.compute_stencil(slot, &person.pose_map_person);
            }
            // eq. 4.10–4.11: P^I_i = −(1 − rᵢ)·r^I_i weighted by (1 − r̄·w_S), P^S_i = −r^S_i by r̄·w_S.
            let image_weight = (1.0 - voice_weight) * (1.0 - person.reliability);
            let stencil = &self.stencils[slot];
            let width = stencil.columns.1 + 1 - stencil.columns.0;
            for (offset, row) in (stencil.rows.0..=stencil.rows.1).enumerate() {
                let (low, high) = stencil.spans[offset];
                if low > high {
                    continue;
                }
                let first = self.grid.index(stencil.columns.0, row);
                let window = offset * width + low..offset * width + high + 1;
                let potential = &mut self.potential[first + low..first + high + 1];
                let terms = stencil.image[window.clone()].iter().zip(&stencil.voice[window]);
                for (value, (image, voice)) in potential.iter_mut().zip(terms) {
                    *value += -(image_weight * f64::from(*image)) - voice_weight * f64::from(*voice);
                }
            }
            // The body's potential and blocking, in its own small window.
            let body_width = stencil
                .body_columns
                .1
                .wrapping_add(1)
                .wrapping_sub(stencil.body_columns.0);
            if stencil.body_columns.0 <= stencil.body_columns.1 {
                for (offset, row) in (stencil.body_rows.0..=stencil.body_rows.1).enumerate() {
                    let first = self.grid.index(stencil.body_columns.0, row);
                    let window = offset * body_width..(offset + 1) * body_width;
                    let potential = &mut self.potential[first..first + body_width];
                    for (value, body) in potential.iter_mut().zip(&stencil.body[window.clone()]) {
                        *value += body;
                    }
                    let blocked = &mut self.blocked[first..first + body_width];
                    for (cell, body_blocked) in blocked.iter_mut().zip(&stencil.body_blocked[window]) {
                        *cell |= body_blocked;
                    }
                }
            }
        }
        Ok(())
    }

    /// The number of people in the last update.
    pub fn people(&self) -> usize {
        self.people
    }

    fn compute_stencil(&mut self, slot: usize, pose: &Pose) {
        let params = self.params;
        let robot_radius = self.robot_radius;
        let body_reach = params.person_radius + params.obstacle.extent(robot_radius);
        let reach = params.person_cutoff.max(body_reach);
        let grid = self.grid;
        let stencil = &mut self.stencils[slot];
        stencil.pose = Some(*pose);
        stencil.spans.clear();
        stencil.body.clear();
        stencil.body_blocked.clear();
        stencil.body_columns = (1, 0);
        stencil.body_rows = (1, 0);
        let Some((columns, rows)) = grid.window(&pose.position, reach) else {
            stencil.columns = (1, 0);
            stencil.rows = (1, 0);
            stencil.image.clear();
            stencil.voice.clear();
            return;
        };
        stencil.columns = columns;
        stencil.rows = rows;
        let width = columns.1 + 1 - columns.0;
        let cells = width * (rows.1 + 1 - rows.0);
        // Within the capacity reserved in `new`: no allocation.
        stencil.image.resize(cells, 0.0);
        stencil.voice.resize(cells, 0.0);

        let cutoff_squared = params.person_cutoff * params.person_cutoff;
        let taper_start = (params.person_cutoff - params.person_taper).max(0.0);
        let taper_scale = 1.0 / (cutoff_squared - taper_start * taper_start).max(f64::MIN_POSITIVE);
        let (sin, cos) = pose.yaw.sin_cos();
        let resolution = grid.resolution;
        let centre_x = |column: usize| grid.origin.x + (column as f64 + 0.5) * resolution - pose.position.x;
        let centre_y = |row: usize| grid.origin.y + (row as f64 + 0.5) * resolution - pose.position.y;
        let built_in = matches!(self.sensing.image, ImageCharacteristic::BuiltIn);
        let inverse_peak_squared = 1.0 / (IMAGE_PEAK_DISTANCE * IMAGE_PEAK_DISTANCE);
        let slope_per_radian = IMAGE_ANGULAR_SLOPE_PER_DEGREE * 180.0 / std::f64::consts::PI;
        for (offset, row) in (rows.0..=rows.1).enumerate() {
            let dy = centre_y(row);
            let images = &mut stencil.image[offset * width..(offset + 1) * width];
            let voices = &mut stencil.voice[offset * width..(offset + 1) * width];
            if built_in {
                // Only the columns near the cut-off circle are evaluated (the square window
                // holds 27 % more); a cell of the span beyond the cut-off gets taper 0, so
                // exactly 0 as in the general loop below.
                images.fill(0.0);
                voices.fill(0.0);
                let half_squared = cutoff_squared - dy * dy;
                if half_squared <= 0.0 {
                    stencil.spans.push((1, 0));
                    continue;
                }
                let half = half_squared.sqrt();
                let to_column = |x: f64| (x - grid.origin.x) / resolution - 0.5;
                let low = (to_column(pose.position.x - half).floor() - 1.0).max(columns.0 as f64) as usize;
                let high = (to_column(pose.position.x + half).ceil() + 1.0).min(columns.1 as f64) as usize;
                if low > high {
                    stencil.spans.push((1, 0));
                    continue;
                }
                stencil.spans.push((low - columns.0, high - columns.0));
                let span = low - columns.0..high + 1 - columns.0;
                // In f32, four cells to an SSE register: the characteristics are known to a
                // few digits, the terms stay within about 1e-7 of the f64 formula. The first
                // cell's offset from the person is taken in f64, so f32 only ever holds offsets
                // up to the cut-off, wherever the person is on the map.
                let first_x = grid.origin.x + (low as f64 + 0.5) * resolution - pose.position.x;
                let (first_x, step_x, dy) = (first_x as f32, resolution as f32, dy as f32);
                let (cos, sin) = (cos as f32, sin as f32);
                let (cutoff_squared, taper_scale) = (cutoff_squared as f32, taper_scale as f32);
                let (inverse_peak_squared, slope_per_radian) =
                    (inverse_peak_squared as f32, slope_per_radian as f32);
                let voice_falloff = VOICE_FALLOFF as f32;
                for (k, (image, voice)) in images[span.clone()]
                    .iter_mut()
                    .zip(voices[span].iter_mut())
                    .enumerate()
                {
                    let dx = first_x + k as i32 as f32 * step_x;
                    let distance_squared = dx * dx + dy * dy;
                    let x = ((cutoff_squared - distance_squared) * taper_scale).clamp(0.0, 1.0);
                    let taper = x * x * (3.0 - 2.0 * x);
                    let angle = abs_atan2_approx_f32(cos * dy - sin * dx, cos * dx + sin * dy);
                    // `image_distance_factor · image_angular_factor` and the voice term,
                    // inlined (d² is finite here, the angle already in [0, π]), their two
                    // divisions done as one.
                    let u = distance_squared * inverse_peak_squared;
                    let (bell_denominator, voice_denominator) =
                        (1.0 + u * u, 1.0 + voice_falloff * distance_squared);
                    let inverse = 1.0 / (bell_denominator * voice_denominator);
                    let bell = 2.0 * u * voice_denominator * inverse;
                    *image = bell * bell * (1.0 - slope_per_radian * angle) * taper;
                    *voice = taper * bell_denominator * inverse;
                }
                continue;
            }
            stencil.spans.push((0, width - 1));
            for ((image, voice), column) in images
                .iter_mut()
                .zip(voices.iter_mut())
                .zip(columns.0..=columns.1)
            {
                let dx = centre_x(column);
                let distance_squared = dx * dx + dy * dy;
                if distance_squared >= cutoff_squared {
                    *image = 0.0;
                    *voice = 0.0;
                    continue;
                }
                // Smoothstep in d² from 1 at the taper's start to 0 at the cut-off.
                let x = ((cutoff_squared - distance_squared) * taper_scale).min(1.0);
                let taper = x * x * (3.0 - 2.0 * x);
                let angle = atan2_approx(cos * dy - sin * dx, cos * dx + sin * dy);
                *image = (self.sensing.image.evaluate(distance_squared, angle) * taper) as f32;
                *voice = (taper / (1.0 + VOICE_FALLOFF * distance_squared)) as f32;
            }
        }
        // The body: a disc of the person's radius, inflated by the robot's, near the centre only.
        if let Some((body_columns, body_rows)) = grid.window(&pose.position, body_reach) {
            stencil.body_columns = body_columns;
            stencil.body_rows = body_rows;
            for row in body_rows.0..=body_rows.1 {
                let dy = centre_y(row);
                for column in body_columns.0..=body_columns.1 {
                    let dx = centre_x(column);
                    let clearance = (dx * dx + dy * dy).sqrt() - params.person_radius - robot_radius;
                    stencil.body.push(params.obstacle.potential(clearance));
                    stencil.body_blocked.push(clearance < 0.0);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ObstacleKey;
    use crate::mpf::destination::{field_minimum, TIE_TOLERANCE};
    use crate::mpf::sensing::{image_characteristic, voice_characteristic};

    fn room() -> (Grid, Aabb) {
        let map = Aabb {
            min: Point::new(0.0, 0.0),
            max: Point::new(6.0, 6.0),
        };
        (Grid::covering(&map, 0.05).unwrap(), map)
    }

    /// A field over `room()` with no extra obstacles, a 0.2 m robot and default parameters.
    fn empty_field(grid: Grid, map: &Aabb) -> MultimodalField {
        MultimodalField::new(
            grid,
            map,
            &[],
            0.2,
            FieldParams::default(),
            SensingModel::default(),
        )
    }

    #[test]
    fn obstacle_potential_is_continuous_and_zero_beyond_reach() {
        let params = ObstacleParams::default();
        assert_eq!(params.potential(params.reach), 0.0);
        assert_eq!(params.potential(1.0), 0.0);
        assert!(params.potential(params.reach - 1e-9) < 1e-9);
        assert!((params.potential(-1.0) - params.amplitude).abs() < 1e-12);
        let mut previous = params.potential(-0.5);
        for step in 1..=1000 {
            let value = params.potential(-0.5 + step as f64 * 0.001);
            assert!(
                value <= previous && previous - value < 0.02,
                "jump at step {step}"
            );
            previous = value;
        }
    }

    #[test]
    fn signed_distance_of_rect_is_negative_inside() {
        let shape = Shape::Rect {
            length: 2.0,
            width: 1.0,
        };
        let pose = Pose::new(1.0, 1.0, std::f64::consts::FRAC_PI_2);
        assert!((signed_distance(&shape, &pose, &Point::new(1.0, 1.0)) + 0.5).abs() < 1e-12);
        assert!((signed_distance(&shape, &pose, &Point::new(2.0, 1.0)) - 0.5).abs() < 1e-12);
        assert!((signed_distance(&shape, &pose, &Point::new(1.0, 2.5)) - 0.5).abs() < 1e-12);
        let obstacle = Obstacle::new(ObstacleKey::Object(0), shape, pose);
        let outside = Point::new(2.3, 2.6);
        assert!(
            (signed_distance(&shape, &pose, &outside) - obstacle.distance_to_point(&outside)).abs() < 1e-12
        );
    }

    #[test]
    fn field_of_one_person_matches_the_formula() {
        let (grid, map) = room();
        let mut field = empty_field(grid, &map);
        let person = PersonEstimate {
            pose_map_person: Pose::new(3.0, 3.0, 0.3),
            reliability: 0.6,
        };
        field.update(&[person], 0.9).unwrap();
        let cell = grid.cell_at(&Point::new(4.0, 3.4)).unwrap();
        let point = grid.centre(cell);
        let offset = point - person.pose_map_person.position;
        let angle = offset.y.atan2(offset.x) - 0.3;
        let (r, w) = (0.6, 0.9);
        let expected = -(1.0 - r * w) * (1.0 - r) * image_characteristic(offset.norm(), angle)
            - r * w * voice_characteristic(offset.norm());
        assert!((field.potential()[cell] - expected).abs() < 1e-7);

        // Every cell inside the taper's start: the f32 stencil stays within 1e-6 of the f64
        // formula (the body's own terms are kept out: only cells beyond 1 m).
        let params = FieldParams::default();
        let mut worst: f64 = 0.0;
        for cell in 0..grid.len() {
            let offset = grid.centre(cell) - person.pose_map_person.position;
            let d = offset.norm();
            if !(1.0..params.person_cutoff - params.person_taper).contains(&d) {
                continue;
            }
            let angle = (offset.y.atan2(offset.x) - 0.3 + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            let expected =
                -(1.0 - r * w) * (1.0 - r) * image_characteristic(d, angle) - r * w * voice_characteristic(d);
            worst = worst.max((field.potential()[cell] - field.obstacle_potential()[cell] - expected).abs());
        }
        assert!(worst < 1e-6, "worst {worst}");
    }

    #[test]
    fn mirror_image_places_tie_and_go_to_the_robots_side() {
        // A wide map with the person far from column 0 (f32 offsets must not grow with the
        // map), facing +y on a cell boundary: the field is mirror-symmetric about x = 22, its
        // minimum is a pair of mirrored cells, and the tie rule picks the robot's side.
        let map = Aabb {
            min: Point::new(0.0, 0.0),
            max: Point::new(26.0, 6.0),
        };
        let grid = Grid::covering(&map, 0.05).unwrap();
        let mut field = empty_field(grid, &map);
        let person = PersonEstimate {
            pose_map_person: Pose::new(22.0, 2.0, std::f64::consts::FRAC_PI_2),
            reliability: 0.5,
        };
        for voice_importance in [0.1, 0.9] {
            field.update(&[person], voice_importance).unwrap();
            let (potential, blocked) = (field.potential(), field.blocked());
            let mut worst: f64 = 0.0;
            // Within the person's reach; the map's own edges are not symmetric about x = 22.
            for cell in (0..grid.len()).filter(|&c| (grid.centre(c).x - 22.0).abs() < 3.5) {
                let mirror = grid.cell_at(&Point::new(44.0 - grid.centre(cell).x, grid.centre(cell).y));
                if let Some(mirror) = mirror {
                    worst = worst.max((potential[cell] - potential[mirror]).abs());
                }
            }
            assert!(worst < TIE_TOLERANCE, "mirror cells differ by {worst}");
            // And the f32 stencil stays within 1e-6 of the f64 formula this far from column 0.
            let (r, w) = (0.5, voice_importance);
            let mut error: f64 = 0.0;
            for cell in 0..grid.len() {
                let offset = grid.centre(cell) - person.pose_map_person.position;
                let d = offset.norm();
                if (1.0..2.5).contains(&d) {
                    let angle = offset.y.atan2(offset.x) - std::f64::consts::FRAC_PI_2;
                    let expected = -(1.0 - r * w) * (1.0 - r) * image_characteristic(d, angle)
                        - r * w * voice_characteristic(d);
                    error = error.max((potential[cell] - field.obstacle_potential()[cell] - expected).abs());
                }
            }
            assert!(error < 1e-6, "{error} from the formula");
            let left = field_minimum(&grid, potential, blocked, &Point::new(15.0, 5.0)).unwrap();
            let right = field_minimum(&grid, potential, blocked, &Point::new(25.5, 5.0)).unwrap();
            let (left, right) = (grid.centre(left), grid.centre(right));
            assert!(left.x < 22.0 && right.x > 22.0, "{left:?} {right:?}");
            assert!((left.x + right.x - 44.0).abs() < 1e-9 && (left.y - right.y).abs() < 1e-9);
        }
    }

    #[test]
    fn unchanged_pose_reuses_the_stencil_with_new_weights() {
        let (grid, map) = room();
        let mut field = empty_field(grid, &map);
        let mut person = PersonEstimate {
            pose_map_person: Pose::new(2.0, 2.5, 1.0),
            reliability: 0.2,
        };
        field.update(&[person], 0.5).unwrap();
        person.reliability = 0.7;
        field.update(&[person], 0.5).unwrap();
        let reused = field.potential().to_vec();
        let mut fresh = empty_field(grid, &map);
        fresh.update(&[person], 0.5).unwrap();
        assert_eq!(reused, fresh.potential());
    }

    #[test]
    fn person_terms_vanish_beyond_the_cutoff() {
        let (grid, map) = room();
        let mut field = empty_field(grid, &map);
        let person = PersonEstimate {
            pose_map_person: Pose::new(1.0, 1.0, 0.0),
            reliability: 0.5,
        };
        field.update(&[person], 0.5).unwrap();
        let far = grid.cell_at(&Point::new(4.5, 1.0)).unwrap();
        assert_eq!(field.potential()[far], field.obstacle_potential()[far]);
    }

    #[test]
    fn bad_people_are_refused() {
        let (grid, map) = room();
        let mut field = empty_field(grid, &map);
        let good = PersonEstimate {
            pose_map_person: Pose::new(1.0, 1.0, 0.0),
            reliability: 0.5,
        };
        let mut nan = good;
        nan.pose_map_person.yaw = f64::NAN;
        assert_eq!(
            field.update(&[good, nan], 0.5),
            Err(FieldUpdateError::NonFinitePose(1))
        );
        let mut high = good;
        high.reliability = 1.5;
        assert!(matches!(
            field.update(&[high], 0.5),
            Err(FieldUpdateError::ReliabilityOutOfRange { index: 0, .. })
        ));
        assert_eq!(
            field.update(&[good], -0.1),
            Err(FieldUpdateError::VoiceImportanceOutOfRange(-0.1))
        );
        assert_eq!(
            field.update(&[good; MAX_PEOPLE + 1], 0.5),
            Err(FieldUpdateError::TooManyPeople(MAX_PEOPLE + 1))
        );
    }

    #[test]
    fn escape_potential_raises_the_field_without_blocking() {
        let (grid, map) = room();
        let mut field = empty_field(grid, &map);
        let point = Point::new(3.0, 3.0);
        let cell = grid.cell_at(&point).unwrap();
        field.add_escape_potential(point, 0.1).unwrap();
        field.update(&[], 0.5).unwrap();
        assert!(field.potential()[cell] > 0.9);
        assert!(!field.blocked()[cell]);
        field.clear_escape_potentials();
        field.update(&[], 0.5).unwrap();
        assert_eq!(field.potential()[cell], 0.0);
    }
}
