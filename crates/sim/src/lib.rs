//! Planar scene simulator with ground truth for `articulate`.
//!
//! Takes a [`SceneSpec`] — image size, one or more articulated objects ([`ObjectSpec`]: textured
//! polygon links joined by revolute and prismatic joints), a background (wood table or white
//! poster board) and switchable image [`Nuisances`] — and a seed. Gives what an overhead camera
//! would film while a robot pushes the object: RGB8 frames ([`image::RgbImage`]) and the
//! [`GroundTruth`] of every link pose, joint value and manipulator position in every frame,
//! with [`GroundTruth::link_at`] to label image points by body.
//!
//! * [`simulate`] records the exploratory push (default 60 frames): random initial placement and
//!   configuration, the manipulator reaches in, pushes, and may withdraw; every link moves
//!   relative to the table and to each neighbour.
//! * [`Scene`] is the same world as a stateful API for closed-loop manipulation: query joint
//!   values, render the current frame, [`Scene::push`] a link (the response has seeded error, so
//!   the controller must close the loop), [`Scene::withdraw`], [`Scene::wait`].
//! * [`write_recording`] writes `frame_0000.png`… and `truth.json`.
//! * [`paper_object`] builds the paper's five objects ([`PAPER_OBJECTS`]); [`family_spec`] builds
//!   harder scenes ([`FAMILIES`]: a serial chain, a branching mechanism, a prismatic slider, two
//!   objects at once, and paper objects under a moving camera, on another background, in harsher
//!   light or with the manipulator reaching across).
//!
//! Examples: `examples/paper_frames.rs` writes recordings of the five objects (flags `--wood`,
//! `--camera`, `--clean`), `examples/bench.rs` times rendering, `examples/zoom.rs` enlarges a crop.
//!
//! Coordinates are image pixels, x right, y down, pixel centres at integer coordinates; angles
//! are radians (positive turns +x towards +y). Output is deterministic: the same spec and seed
//! give byte-identical frames for any rayon thread count.
//!
//! ```
//! use articulate_sim::{paper_object, simulate, SceneSpec};
//!
//! let mut spec = SceneSpec::new(vec![paper_object("scissors").unwrap()]);
//! spec.width = 320;
//! spec.height = 240;
//! spec.frames = 8;
//! let rec = simulate(&spec, 7).unwrap();
//! assert_eq!(rec.frames.len(), 8);
//! assert_eq!(rec.frames[0].dimensions(), (320, 240));
//! let truth = &rec.truth;
//! assert_eq!((truth.frame_count, truth.links.len(), truth.joints.len()), (8, 2, 1));
//! // The pivot is on the scissors in frame 0, and the blades open or close during the push.
//! let pivot = truth.joints[0].position;
//! assert!(truth.link_at(0, pivot[0], pivot[1]).is_some());
//! let values = &truth.joints[0].values;
//! assert!((values[7] - values[0]).abs() > 0.3);
//! ```

mod families;
mod geom;
mod io;
mod object;
mod paper;
mod render;
mod rng;
mod scene;
mod spec;
mod texture;
mod truth;

pub use families::{
    caliper, family_description, family_spec, folding_rule, pocket_knife, FAMILIES,
};
pub use geom::{
    circle, ellipse, inside_even_odd, mirror_y, polygon, polygon_area, polygon_centroid, rect,
    scale_polygon, segment_distance, signed_distance, Point, Polygon, Pose2,
};
pub use io::{
    encode_png, frame_file_name, read_truth, write_frames, write_recording, write_truth, SimError,
    TRUTH_FILE,
};
pub use object::{JointKind, JointSpec, LinkSpec, Material, ObjectSpec, Part};
pub use paper::{paper_object, pliers, scissors, shears, stapler, toy, PAPER_OBJECTS};
pub use scene::{push_starts, simulate, Recording, Scene};
pub use spec::{
    Background, ManipulatorParams, MotionParams, Nuisances, PushParams, RenderParams, SceneSpec,
    DEFAULT_FRAMES, DEFAULT_HEIGHT, DEFAULT_WIDTH,
};
pub use truth::{Body, Capsule, GroundTruth, JointTruth, LinkTruth, ManipulatorTruth, ObjectTruth};

#[cfg(test)]
mod tests;
