//! Partial bodies, end to end from tracks: a link whose features are lost part-way gets its body
//! and its joint; features dragged along by the manipulator do not.

use articulate_cluster::{cluster_graph, HcsParams};
use articulate_graph::{build_graph, GraphParams};
use articulate_joints::{find_joints, JointKind, JointParams, Relation};
use articulate_traj::{FrameRecord, Status, TrackHeader, TrackPoint, TrackSet, TrackSetBuilder};

const FRAMES: u32 = 40;
/// The pivot between the handle and the blade, frame 0.
const PIVOT: [f32; 2] = [230.0, 150.0];

/// Deterministic jitter in [-0.05, 0.05] px.
fn jitter(id: u32, frame: u32, axis: u32) -> f32 {
    let mut h = id.wrapping_mul(0x9E37_79B9) ^ frame.wrapping_mul(0x85EB_CA6B) ^ axis;
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    (h % 1001) as f32 / 10_000.0 - 0.05
}

/// One feature: frame-0 position, motion `at(p0, t)`, last frame tracked.
struct Feature {
    p0: [f32; 2],
    at: fn([f32; 2], u32) -> [f32; 2],
    last: u32,
}

fn handle(p: [f32; 2], t: u32) -> [f32; 2] {
    // Slides and turns slowly on the board (not about a fixed point: not jointed to it).
    let t = t as f32;
    let (s, c) = (0.004 * t).sin_cos();
    let d = [p[0] - 170.0, p[1] - 140.0];
    [
        170.0 + c * d[0] - s * d[1] + 0.5 * t,
        140.0 + s * d[0] + c * d[1] + 0.02 * t * t,
    ]
}

fn blade(p: [f32; 2], t: u32) -> [f32; 2] {
    // Turns about the pivot, which moves with the handle.
    let a = 0.012 * t as f32;
    let (s, c) = a.sin_cos();
    let d = [p[0] - PIVOT[0], p[1] - PIVOT[1]];
    handle(
        [
            PIVOT[0] + c * d[0] - s * d[1],
            PIVOT[1] + s * d[0] + c * d[1],
        ],
        t,
    )
}

fn still(p: [f32; 2], _t: u32) -> [f32; 2] {
    p
}

fn dragged(p: [f32; 2], t: u32) -> [f32; 2] {
    // Still until the manipulator arrives at frame 10, then along with it, straight.
    [p[0], p[1] - 1.2 * t.saturating_sub(10) as f32]
}

fn dragged_turning(p: [f32; 2], t: u32) -> [f32; 2] {
    // Along with a manipulator that turns as it goes: no joint with anything.
    let s = t.saturating_sub(10) as f32;
    let (sn, c) = (0.01 * s).sin_cos();
    let d = [p[0] - 340.0, p[1] - 250.0];
    [
        340.0 + c * d[0] - sn * d[1] + 0.03 * s * s,
        250.0 + sn * d[0] + c * d[1] - 1.2 * s,
    ]
}

/// The scene: a board of still features with a bare patch, a handle sliding right, a blade
/// turning on it whose features are lost from frame 24 on but for two, and (when `drag`) a group
/// in the bare patch that the manipulator drags away, `drag_complete` of them to the last frame.
fn scene(drag: bool, drag_complete: usize) -> TrackSet {
    scene_with(drag, drag_complete, dragged)
}

fn scene_with(
    drag: bool,
    drag_complete: usize,
    drag_motion: fn([f32; 2], u32) -> [f32; 2],
) -> TrackSet {
    let mut features = Vec::new();
    for i in 0..12 {
        for j in 0..8 {
            let p = [20.0 + 35.0 * i as f32, 20.0 + 40.0 * j as f32];
            // The bare patch where the dragged group sits.
            if (300.0..400.0).contains(&p[0]) && (180.0..300.0).contains(&p[1]) {
                continue;
            }
            // Clear of the object.
            if (140.0..290.0).contains(&p[0]) && (100.0..210.0).contains(&p[1]) {
                continue;
            }
            features.push(Feature {
                p0: p,
                at: still,
                last: FRAMES - 1,
            });
        }
    }
    for i in 0..5 {
        for j in 0..4 {
            features.push(Feature {
                p0: [150.0 + 14.0 * i as f32, 120.0 + 15.0 * j as f32],
                at: handle,
                last: FRAMES - 1,
            });
        }
    }
    for i in 0..4 {
        for j in 0..4 {
            let k = i * 4 + j;
            features.push(Feature {
                p0: [240.0 + 12.0 * i as f32, 130.0 + 13.0 * j as f32],
                at: blade,
                last: if k < 2 { FRAMES - 1 } else { 24 + (k % 5) },
            });
        }
    }
    if drag {
        for k in 0..5u32 {
            features.push(Feature {
                p0: [320.0 + 11.0 * k as f32, 250.0 + 7.0 * (k % 2) as f32],
                at: drag_motion,
                last: if (k as usize) < drag_complete {
                    FRAMES - 1
                } else {
                    30 + k
                },
            });
        }
    }
    let mut b = TrackSetBuilder::new(TrackHeader::new(480, 360, "partial-test"));
    for t in 0..FRAMES {
        let mut points = Vec::new();
        for (id, f) in features.iter().enumerate() {
            let id = id as u32;
            if t <= f.last {
                let q = (f.at)(f.p0, t);
                points.push(TrackPoint::tracked(
                    id,
                    q[0] + jitter(id, t, 0),
                    q[1] + jitter(id, t, 1),
                ));
            } else if t == f.last + 1 {
                points.push(TrackPoint {
                    id,
                    x: 0.0,
                    y: 0.0,
                    status: Status::Diverged,
                });
            }
        }
        b.push(&FrameRecord { frame: t, points }).unwrap();
    }
    b.build()
}

fn with_partial() -> GraphParams {
    GraphParams {
        partial: true,
        ..GraphParams::default()
    }
}

fn learn(tracks: &TrackSet, partial: bool) -> articulate_joints::JointSet {
    let graph = build_graph(
        tracks,
        &GraphParams {
            partial,
            ..GraphParams::default()
        },
    )
    .unwrap();
    let hcs = HcsParams {
        partial_bodies: partial,
        ..HcsParams::default()
    };
    let bodies = cluster_graph(graph, &hcs).unwrap();
    bodies.validate().unwrap();
    find_joints(bodies, &JointParams::default()).unwrap()
}

#[test]
fn the_graph_carries_partial_tracks_without_edges() {
    let g = build_graph(&scene(false, 0), &with_partial()).unwrap();
    g.validate().unwrap();
    assert_eq!(g.partial.len(), 14, "the blade's lost features");
    let complete = g.complete_len();
    assert!(g.edges.iter().all(|e| (e[1] as usize) < complete));
    for (k, &seen) in g.partial.iter().enumerate() {
        let f = &g.features[complete + k];
        assert!((25..=29).contains(&seen), "{seen}");
        assert_eq!(g.observed_frames(complete + k), seen);
        // Held at the last position tracked.
        assert_eq!(f.positions[seen as usize - 1], *f.positions.last().unwrap());
    }
    let off = build_graph(&scene(false, 0), &GraphParams::default()).unwrap();
    assert!(off.partial.is_empty());
    assert_eq!(off.features.len(), complete);
    assert_eq!(off.edges, g.edges, "partial vertices change no edge");
}

#[test]
fn a_link_that_lost_its_features_gets_a_partial_body_and_its_joint() {
    let tracks = scene(false, 0);
    // The paper's rule: the blade's two complete features are noise, and there is no joint.
    let paper = learn(&tracks, false);
    assert_eq!(paper.bodies.bodies.len(), 2, "board and handle");
    assert!(paper.joints.is_empty());

    let js = learn(&tracks, true);
    assert_eq!(js.bodies.bodies.len(), 3, "board, handle, blade");
    let blade = js
        .bodies
        .bodies
        .iter()
        .find(|b| b.observed_frames < FRAMES)
        .expect("a partial body");
    assert!(
        (24..=29).contains(&blade.observed_frames),
        "{}",
        blade.observed_frames
    );
    assert!(blade.vertices.len() >= 4);
    // Its features are the blade's: their frame-0 positions lie on it.
    for &v in &blade.vertices {
        let p = js.bodies.graph.features[v as usize].positions[0];
        assert!(
            (235.0..290.0).contains(&p[0]) && (125.0..180.0).contains(&p[1]),
            "{p:?}"
        );
    }
    assert_eq!(js.joints.len(), 1, "{:?}", js.joints);
    let j = &js.joints[0];
    assert_eq!(j.kind, JointKind::Revolute);
    assert!(j.bodies.contains(&blade.id));
    let e = (j.position[0] - PIVOT[0] as f64).hypot(j.position[1] - PIVOT[1] as f64);
    assert!(e < 1.0, "pivot {:?} is {e:.2} px off", j.position);
    assert_eq!(j.values.len(), FRAMES as usize);
    // The turn observed: 0.012 rad per frame over the frames the blade was seen in.
    let turn = 0.012 * (blade.observed_frames - 1) as f64;
    assert!((j.range - turn).abs() < 0.02, "{} against {turn}", j.range);
    // The blade and the board: not connected (the handle slides).
    let board = js
        .pairs
        .iter()
        .find(|p| p.bodies.contains(&0) && p.bodies.contains(&blade.id))
        .unwrap();
    assert_eq!(board.relation, Relation::Disconnected);
}

#[test]
fn features_the_manipulator_drags_found_no_body() {
    // All of them lost: not anchored (turning as it goes, it is jointed to nothing).
    let js = learn(&scene_with(true, 0, dragged_turning), true);
    assert_eq!(js.bodies.bodies.len(), 3, "{:?}", js.bodies.bodies);
    assert_eq!(js.joints.len(), 1, "{:?}", js.joints);
    // One carried to the end: anchored, but jointed to the board (a straight push), so dropped.
    let js = learn(&scene(true, 1), true);
    assert_eq!(js.bodies.bodies.len(), 3, "{:?}", js.bodies.bodies);
    assert_eq!(js.joints.len(), 1, "{:?}", js.joints);
    for &v in js.bodies.bodies.iter().flat_map(|b| &b.vertices) {
        let p = js.bodies.graph.features[v as usize].positions[0];
        assert!(!((315.0..380.0).contains(&p[0]) && (245.0..260.0).contains(&p[1])));
    }
}
