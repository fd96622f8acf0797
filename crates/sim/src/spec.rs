//! What a scene is made of and every tunable number of the simulator.

use serde::{Deserialize, Serialize};

use crate::object::ObjectSpec;
use crate::paper::paper_object;
use crate::SimError;

/// Default image width (the paper's web camera).
pub const DEFAULT_WIDTH: u32 = 640;
/// Default image height.
pub const DEFAULT_HEIGHT: u32 = 480;
/// Default number of frames of the exploratory push.
pub const DEFAULT_FRAMES: usize = 60;

/// What lies under the objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Background {
    /// A wooden table top: planks, grain, knots, pores, stains.
    #[default]
    WoodTable,
    /// A white poster board covering most of the view, the table showing at the borders.
    PosterBoard,
}

/// Which image nuisances are rendered. All on by default except camera motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Nuisances {
    /// Global gain/bias drift over the sequence, a slowly changing brightness gradient and vignetting.
    pub lighting_drift: bool,
    /// Additive specular blobs fixed in image coordinates (saturating).
    pub highlights: bool,
    /// Gaussian sensor noise.
    pub sensor_noise: bool,
    /// Slight optical blur.
    pub blur: bool,
    /// Draw the manipulator (it occludes what lies under it).
    pub manipulator: bool,
    /// Soft shadow of the manipulator and small drop shadows of the objects.
    pub shadows: bool,
    /// Slow drift and rotation of the whole image (off by default).
    pub camera_motion: bool,
}

impl Default for Nuisances {
    fn default() -> Self {
        Nuisances {
            lighting_drift: true,
            highlights: true,
            sensor_noise: true,
            blur: true,
            manipulator: true,
            shadows: true,
            camera_motion: false,
        }
    }
}

impl Nuisances {
    /// Everything off: only table, objects and anti-aliasing (for exact tests).
    pub fn none() -> Self {
        Nuisances {
            lighting_drift: false,
            highlights: false,
            sensor_noise: false,
            blur: false,
            manipulator: false,
            shadows: false,
            camera_motion: false,
        }
    }
}

/// Magnitudes of the rendered nuisances.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RenderParams {
    /// Standard deviation of the sensor noise, grey levels.
    pub noise_sigma: f64,
    /// Weight of each neighbour in the 3-tap separable blur `[w, 1-2w, w]` (0.17 ≈ σ 0.6 px).
    pub blur_weight: f64,
    /// Largest relative deviation of the global gain over time.
    pub gain_amplitude: f64,
    /// Largest additive brightness offset over time, grey levels.
    pub bias_amplitude: f64,
    /// Largest relative brightness change across the image (light from a window on one side).
    pub gradient_amplitude: f64,
    /// Relative darkening at the image corners.
    pub vignette: f64,
    /// Range of the periods of the lighting drift, frames.
    pub drift_period_frames: [f64; 2],
    /// Number of specular highlights `[min, max]`.
    pub highlight_count: [usize; 2],
    /// Peak added brightness of a highlight, grey levels.
    pub highlight_peak: [f64; 2],
    /// Standard deviation of a highlight's blob along its long axis, pixels.
    pub highlight_sigma_px: [f64; 2],
    /// Displacement of an object's drop shadow, pixels.
    pub object_shadow_offset_px: [f64; 2],
    /// Half width of the drop shadow's penumbra, pixels.
    pub object_shadow_softness_px: f64,
    /// Darkening in the core of a drop shadow (0–1).
    pub object_shadow_strength: f64,
    /// Largest camera drift, pixels.
    pub camera_shift_px: f64,
    /// Largest camera rotation, radians.
    pub camera_rotation_rad: f64,
    /// Range of the periods of the camera drift, frames.
    pub camera_period_frames: [f64; 2],
    /// Range of the gap between the poster board and the image border, pixels.
    pub poster_inset_px: [f64; 2],
}

impl Default for RenderParams {
    fn default() -> Self {
        RenderParams {
            noise_sigma: 2.0,
            blur_weight: 0.17,
            gain_amplitude: 0.15,
            bias_amplitude: 6.0,
            gradient_amplitude: 0.08,
            vignette: 0.10,
            drift_period_frames: [50.0, 140.0],
            highlight_count: [2, 3],
            highlight_peak: [90.0, 170.0],
            highlight_sigma_px: [8.0, 22.0],
            object_shadow_offset_px: [1.5, 2.2],
            object_shadow_softness_px: 1.6,
            object_shadow_strength: 0.3,
            camera_shift_px: 4.0,
            camera_rotation_rad: 0.01,
            camera_period_frames: [120.0, 260.0],
            poster_inset_px: [6.0, 40.0],
        }
    }
}

/// Shape and look of the manipulator: a thick arm ending in a finger with a round fingertip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ManipulatorParams {
    /// Radius of the fingertip disk, pixels.
    pub tip_radius: f64,
    /// Half width of the finger, pixels.
    pub finger_half_width: f64,
    /// Length of the finger from the fingertip centre to the arm, pixels.
    pub finger_length: f64,
    /// Half width of the arm, pixels.
    pub arm_half_width: f64,
    /// Length of the arm (long enough to always reach out of the view), pixels.
    pub arm_length: f64,
    /// Arm colour (dark).
    pub color: [f32; 3],
    /// Fingertip colour (black rubber).
    pub tip_color: [f32; 3],
    /// Displacement of the arm's shadow (the arm is high above the table), pixels.
    pub shadow_offset_px: [f64; 2],
    /// Half width of the shadow's penumbra, pixels.
    pub shadow_softness_px: f64,
    /// Darkening in the core of the shadow (0–1).
    pub shadow_strength: f64,
    /// How far beyond the image border the fingertip starts and ends, pixels.
    pub out_of_view_margin_px: f64,
}

impl Default for ManipulatorParams {
    fn default() -> Self {
        ManipulatorParams {
            tip_radius: 9.0,
            finger_half_width: 6.5,
            finger_length: 34.0,
            arm_half_width: 17.0,
            arm_length: 2000.0,
            color: [58.0, 60.0, 66.0],
            tip_color: [32.0, 31.0, 30.0],
            shadow_offset_px: [9.0, 13.0],
            shadow_softness_px: 7.0,
            shadow_strength: 0.42,
            out_of_view_margin_px: 30.0,
        }
    }
}

/// The exploratory (pre-recorded) push: how much everything moves and when.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MotionParams {
    /// Range of the base link's translation over the push, pixels.
    pub base_translation_px: [f64; 2],
    /// Range of the base link's rotation over the push, radians.
    pub base_rotation_rad: [f64; 2],
    /// Range of each revolute joint's motion, radians.
    pub revolute_rad: [f64; 2],
    /// Range of each prismatic joint's motion, pixels.
    pub prismatic_px: [f64; 2],
    /// Cap on the fastest link point's speed; amplitudes shrink towards their minimum to respect it.
    pub max_speed_px_per_frame: f64,
    /// Fraction of the frames in which the manipulator comes in before pushing.
    pub approach_fraction: f64,
    /// Fraction of the frames left after the push (the manipulator withdraws or rests).
    pub withdraw_fraction: f64,
    /// Probability that the manipulator leaves the view at the end.
    pub withdraw_probability: f64,
    /// Smallest distance between the object and the image border over the push, pixels.
    pub placement_margin_px: f64,
    /// Smallest gap between two objects, pixels.
    pub object_gap_px: f64,
    /// Random placements tried before keeping the least bad one.
    pub placement_attempts: usize,
    /// Range of the manipulator's contact point along the pushed link, as a fraction of the
    /// distance from the joint to the link's farthest point.
    pub contact_lever_fraction: [f64; 2],
    /// Largest angle between the arm and the line from the object centre to the contact, radians.
    pub arm_angle_jitter_rad: f64,
    /// Pushes in the exploration, one after the other, each moving the base and every joint in
    /// its own time window with its own amplitude and direction: 1. In one push the joints of a
    /// chain often move in proportion, and a pair of links that are not joined then moves as if
    /// they were (the paper: "additional interactions will eventually provide evidence for
    /// removing such joints"); the paper used several interactions for the wooden toy.
    pub pushes: usize,
    /// The manipulator reaches in across the object, its arm over the base link (from the
    /// contact toward the base's centre, give or take `arm_angle_jitter_rad`), instead of from
    /// the side away from the object's centre (false). It then hides a band of the base while it
    /// comes in, pushes and leaves, and the band moves over the base as the object moves.
    pub reach_across: bool,
    /// The bases slide without turning in the first push (later pushes turn them as usual). Each
    /// object then moves against the table, and against any other object, as if on a prismatic
    /// joint: a coincidence no single push can tell from a joint, which the next push refutes.
    pub straight_first_push: bool,
}

impl Default for MotionParams {
    fn default() -> Self {
        MotionParams {
            base_translation_px: [30.0, 60.0],
            base_rotation_rad: [5f64.to_radians(), 15f64.to_radians()],
            revolute_rad: [20f64.to_radians(), 45f64.to_radians()],
            prismatic_px: [25.0, 50.0],
            max_speed_px_per_frame: 4.0,
            approach_fraction: 0.15,
            withdraw_fraction: 0.15,
            withdraw_probability: 0.5,
            placement_margin_px: 16.0,
            object_gap_px: 12.0,
            placement_attempts: 400,
            contact_lever_fraction: [0.6, 0.85],
            arm_angle_jitter_rad: 0.6,
            pushes: 1,
            reach_across: false,
            straight_first_push: false,
        }
    }
}

/// How the world answers the controller's pushes ([`crate::Scene::push`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PushParams {
    /// Range of the relative error of the joint's response (friction, compliance); the sign is random.
    pub response_error: [f64; 2],
    /// Standard deviation of the base's slip per pixel of push, pixels.
    pub slip_translation_per_px: f64,
    /// Standard deviation of the base's rotational slip per pixel of push, radians.
    pub slip_rotation_per_px: f64,
    /// Cap on the slip translation, pixels.
    pub max_slip_px: f64,
    /// Fraction of the push's frames spent moving the fingertip to the contact point.
    pub approach_fraction: f64,
    /// Lever arms shorter than this do not turn a revolute joint, pixels.
    pub min_lever_px: f64,
    /// Random turn of the arm away from "straight behind the push", radians.
    pub arm_angle_jitter_rad: f64,
    /// Fraction of a push on the base that turns into rotation about the object centre.
    pub base_rotation_gain: f64,
}

impl Default for PushParams {
    fn default() -> Self {
        PushParams {
            response_error: [0.05, 0.15],
            slip_translation_per_px: 0.02,
            slip_rotation_per_px: 0.0003,
            max_slip_px: 2.0,
            approach_fraction: 0.3,
            min_lever_px: 3.0,
            arm_angle_jitter_rad: 0.3,
            base_rotation_gain: 0.5,
        }
    }
}

/// A scene: image size, objects, background, nuisances and the exploration to record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SceneSpec {
    pub width: u32,
    pub height: u32,
    pub objects: Vec<ObjectSpec>,
    pub background: Background,
    pub nuisances: Nuisances,
    /// Frames of the exploratory push recorded by [`crate::simulate`].
    pub frames: usize,
    pub motion: MotionParams,
    pub render: RenderParams,
    pub manipulator: ManipulatorParams,
    pub push: PushParams,
}

impl Default for SceneSpec {
    fn default() -> Self {
        SceneSpec {
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
            objects: Vec::new(),
            background: Background::default(),
            nuisances: Nuisances::default(),
            frames: DEFAULT_FRAMES,
            motion: MotionParams::default(),
            render: RenderParams::default(),
            manipulator: ManipulatorParams::default(),
            push: PushParams::default(),
        }
    }
}

impl SceneSpec {
    /// Default scene (640×480, wood table, all default nuisances) with these objects.
    pub fn new(objects: Vec<ObjectSpec>) -> Self {
        SceneSpec {
            objects,
            ..SceneSpec::default()
        }
    }

    /// One of the paper's objects on the paper's background: the four tools on the white poster
    /// board, the wooden toy on the wooden table.
    pub fn paper(name: &str) -> Option<Self> {
        let object = paper_object(name)?;
        let background = if name == "toy" {
            Background::WoodTable
        } else {
            Background::PosterBoard
        };
        Some(SceneSpec {
            background,
            ..SceneSpec::new(vec![object])
        })
    }

    /// Checks sizes and objects.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.width < 16 || self.height < 16 || self.width > 8192 || self.height > 8192 {
            return Err(SimError::InvalidSpec(format!(
                "image size {}x{} outside 16..=8192",
                self.width, self.height
            )));
        }
        if self.frames == 0 {
            return Err(SimError::InvalidSpec(
                "a recording needs at least one frame".into(),
            ));
        }
        if self.objects.is_empty() {
            return Err(SimError::InvalidSpec("the scene has no object".into()));
        }
        for o in &self.objects {
            o.validate()?;
        }
        Ok(())
    }
}
