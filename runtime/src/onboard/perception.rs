//! Stage 2 of a tick: perception. Person frames go to the tracker (recognition reliability,
//! eq. 4.1); on a planning tick the tracker decays what it holds (eq. 4.2) and the camera is
//! pointed at the gaze point of the tracked people (eq. 4.13).
//!
//! Nothing here allocates: the observations of a frame and the gaze targets are fixed-capacity
//! (`heapless`, one slot per track).

use controllers::gaze::{gaze_point, GazeTarget};
use controllers::math::{Pose2, Vec2};
use perception_bridge::convert::person_observation;
use perception_bridge::tracking::{
    ObservationError, PersonObservation, PersonTracker, TrackId, TrackerParams, MAX_TRACKS,
};
use perception_bridge::wire::{Gaze, Header, PersonsFrame};
use planner::geometry::Point;
use planner::world::World;

use super::inputs::{is_future_stamped, LoopInputs};
use crate::transport::IpcError;

/// The tracker and the buffers of one frame's observations.
pub struct Perception {
    tracker: PersonTracker,
    /// The observations of the frame being taken in, at most one per track.
    observations: heapless::Vec<PersonObservation, MAX_TRACKS>,
    /// What the tracker made of each of them.
    observation_results: [Option<Result<TrackId, ObservationError>>; MAX_TRACKS],
    gaze_targets: heapless::Vec<GazeTarget, MAX_TRACKS>,
    /// Where the camera sits on the base (REP-105 `base_link → camera`, `frames.camera_mount`).
    camera_mount: Pose2,
}

/// The camera's pose in the map frame, for the robot at `pose` with the camera at `mount` on
/// its base.
pub fn camera_pose(pose: Pose2, mount: Pose2) -> Pose2 {
    let position = pose.to_parent(mount.position);
    Pose2::new(position.x, position.y, pose.yaw + mount.yaw)
}

impl Perception {
    /// A tracker for the scenario `template`: people are expected at its tables. The camera
    /// sits at `camera_mount` on the base: the gaze pan is the camera's.
    pub fn with_camera(template: &World, camera_mount: Pose2) -> Self {
        Self {
            camera_mount,
            ..Self::new(template)
        }
    }

    /// A tracker for the scenario `template` with the camera at the base centre.
    pub fn new(template: &World) -> Self {
        let tables: Vec<_> = template
            .objects
            .iter()
            .filter(|o| o.label == "table")
            .filter_map(|o| o.shape.map(|shape| (shape, o.pose)))
            .collect();
        Self {
            tracker: PersonTracker::new(TrackerParams::default(), &tables),
            observations: heapless::Vec::new(),
            observation_results: [None; MAX_TRACKS],
            gaze_targets: heapless::Vec::new(),
            camera_mount: Pose2::new(0.0, 0.0, 0.0),
        }
    }

    /// The tracked people.
    pub fn tracker(&self) -> &PersonTracker {
        &self.tracker
    }

    /// Drains `perception/persons` into the tracker, seen from `viewpoint`; a malformed frame
    /// or one stamped in the future is counted in `rejected` (the latter in `future_stamped`
    /// too).
    pub fn drain_persons(
        &mut self,
        inputs: &mut impl LoopInputs,
        wake: u64,
        viewpoint: Point,
        rejected: &mut u64,
        future_stamped: &mut u64,
    ) -> Result<(), IpcError> {
        let (observations, observation_results, tracker) = (
            &mut self.observations,
            &mut self.observation_results,
            &mut self.tracker,
        );
        inputs.drain_persons(&mut |frame: &PersonsFrame| match frame.validated() {
            Ok(_) if is_future_stamped(frame.header.stamp_ns, wake) => {
                *rejected += 1;
                *future_stamped += 1;
            }
            Ok(persons) => {
                observations.clear();
                for person in persons {
                    // A frame holds no more persons than there are tracks; were it to, the
                    // ones beyond are left out, as the tracker would refuse them.
                    if observations
                        .push(person_observation(person, frame.header.stamp_ns))
                        .is_err()
                    {
                        break;
                    }
                }
                let count = observations.len();
                tracker.observe_frame(observations, &viewpoint, &mut observation_results[..count]);
            }
            Err(_) => *rejected += 1,
        })?;
        Ok(())
    }

    /// The planning tick at `wake`: decays the tracks, and returns where the camera should
    /// look (eq. 4.13; the pan in the camera's own frame, mounted on the base at `pose`) when
    /// anyone is tracked.
    pub fn planning_tick(&mut self, wake: u64, pose: Option<Pose2>) -> Option<Gaze> {
        self.tracker.advance(wake);
        self.gaze_targets.clear();
        for track in self.tracker.tracks() {
            let target = GazeTarget {
                point: Vec2::new(track.position_map.x, track.position_map.y),
                reliability: track.reliability_at(wake),
            };
            if self.gaze_targets.push(target).is_err() {
                break;
            }
        }
        let point = gaze_point(&self.gaze_targets)?;
        let local = camera_pose(pose?, self.camera_mount).to_local(point);
        Some(Gaze {
            header: Header {
                stamp_ns: wake,
                seq: 0,
            },
            pan: local.y.atan2(local.x),
            point_map: [point.x, point.y],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pan_is_the_mounted_camera_s() {
        // A camera 0.2 m forward, turned 90° left; the robot at (1, 1) facing +x.
        let pose = Pose2::new(1.0, 1.0, 0.0);
        let mount = Pose2::new(0.2, 0.0, core::f64::consts::FRAC_PI_2);
        let camera = camera_pose(pose, mount);
        assert!((camera.position.x - 1.2).abs() < 1e-12 && (camera.position.y - 1.0).abs() < 1e-12);
        // A point straight ahead of the base, 2 m out, is 90° to the camera's right.
        let local = camera.to_local(Vec2::new(3.0, 1.0));
        assert!((local.y.atan2(local.x) + core::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Centred camera: the base's own bearing.
        let centred = camera_pose(pose, Pose2::new(0.0, 0.0, 0.0)).to_local(Vec2::new(3.0, 2.0));
        assert!((centred.y.atan2(centred.x) - 0.5f64.atan()).abs() < 1e-12);
    }
}
